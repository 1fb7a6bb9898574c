"""Tests of pwaopt.transition.file_format: the system files and model files of ``pwaopt transition``."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pwaopt.exceptions import DataError, ModelFileError
from pwaopt.io import checksum
from pwaopt.transition import transition_models
from pwaopt.transition.file_format import (
    FILE_FORMAT,
    equation_text,
    read_switched_system,
    read_transition_models,
    switched_system_from_dict,
    transition_models_json,
    transition_models_to_dict,
    write_transition_models,
)

#: The two-mode example of section 5.5.1 (the models (5.75)).
SPEC = {"A": [[[-0.5, 1], [-0.9, 0]], [[-0.7, 1], [-0.3, 0]]], "B": [[0.8, 0.3], [0.2, 0.4]], "C": [1, 0]}


def _write(tmp_path, doc, name="sys.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_read_a_numeric_system(tmp_path):
    system = read_switched_system(_write(tmp_path, SPEC))
    assert system.n_modes == 2 and not system.symbolic
    np.testing.assert_array_equal(system.A[1], [[-0.7, 1], [-0.3, 0]])
    assert system.B[0].shape == (2, 1) and system.C.shape == (1, 2)  # a flat B is a column, a flat C a row


def test_read_a_symbolic_system_and_one_output_matrix_per_mode():
    doc = {"A": [[["a", 1], ["b", 0]], [["a", 1], [0.5, 0]]], "B": [[1, 0], ["d", 1]],
           "C": [[[1, 0]], [[0, 1]]]}
    system = switched_system_from_dict(doc, symbolic=True)
    assert sorted(system.symbols) == ["a", "b", "d"] and isinstance(system.A[0], ca.SX)
    assert isinstance(system.C, list) and len(system.C) == 2
    assert ca.depends_on(system.A[1], system.symbols["a"])  # one symbol per name


@pytest.mark.parametrize(
    ("doc", "symbolic", "message"),
    [
        ({"A": [[[1]]], "B": [[[1]]]}, False, "needs the key 'C'"),
        ({"A": [], "B": [], "C": [1]}, False, "one matrix per mode"),
        ({"A": [[[1]], [[2]]], "B": [[[1]]], "C": [1]}, False, "'A' has 2 matrices but 'B' has 1"),
        ({"A": [[[1, 2], [3]]], "B": [[[1]]], "C": [1]}, False, "not a rectangular matrix"),
        ({"A": [[["a"]]], "B": [[[1]]], "C": [1]}, False, "add --symbolic"),
        ({"A": [[["a b"]]], "B": [[[1]]], "C": [1]}, True, "not a valid symbol name"),
        ({"A": [[[True]]], "B": [[[1]]], "C": [1]}, False, "must hold numbers"),
        ({"A": [[[None]]], "B": [[[1]]], "C": [1]}, True, "numbers or names"),
    ],
)
def test_bad_systems_are_refused_with_where(doc, symbolic, message):
    with pytest.raises(DataError, match=message) as exc:
        switched_system_from_dict(doc, symbolic=symbolic, where="sys.json")
    assert str(exc.value).startswith("sys.json: ")


def test_models_file_round_trip(tmp_path):
    system = read_switched_system(_write(tmp_path, SPEC))
    tms = transition_models(system.A, system.B, system.C)
    path = write_transition_models(tmp_path / "out.json", tms, n_modes=system.n_modes)
    doc = json.loads(path.read_text())
    assert doc["format"] == FILE_FORMAT and doc["format_version"] == 1 and doc["n_modes"] == 2
    m01 = next(m for m in doc["models"] if m["sequence"] == [0, 1])
    assert m01["alpha"] == [[[-0.9]], [[-0.7]]] and m01["beta"] == [[[0.3]], [[0.2]]]  # (5.75)
    back = read_transition_models(path)
    assert list(back) == list(tms)
    for seq, tm in tms.items():
        for a, b in zip(tm.alpha + tm.beta, back[seq].alpha + back[seq].beta):
            np.testing.assert_array_equal(a, b)
    assert equation_text(back[(0, 1)]) == "y(t+2) = (-0.7) y(t+1) + (-0.9) y(t) + (0.2) u(t+1) + (0.3) u(t)"


def test_symbolic_models_are_written_as_text_and_not_read_back(tmp_path):
    doc = {"A": [[["a", 1], ["b", 0]], [["c", 1], [0.5, 0]]], "B": [[1, 0], ["d", 1]], "C": [[1, 0]]}
    system = switched_system_from_dict(doc, symbolic=True)
    tms = transition_models(system.A, system.B, system.C, symbolic=True)
    out = transition_models_to_dict(tms, n_modes=2, symbols=list(system.symbols))
    assert out["symbolic"] and out["symbols"] == ["a", "b", "c", "d"]
    assert next(m for m in out["models"] if m["sequence"] == [0, 1])["beta"][1] == [["d"]]
    assert "y(t+2) = " in equation_text(tms[(0, 1)])
    path = tmp_path / "sym.json"
    path.write_text(transition_models_json(tms, n_modes=2, symbols=list(system.symbols)))
    with pytest.raises(ModelFileError, match="symbolic coefficients are stored as text"):
        read_transition_models(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"format": "other"}, "not a transition models file"),
        ({"format_version": 2}, "format_version 2 is not supported"),
        ({"models": []}, "non-empty list"),
        ({"models": [{"sequence": [0, 1], "alpha": [[[1.0]]], "beta": []}]}, r"models\[0\] is malformed"),
        ({"order": 1, "models": [{"sequence": [0], "alpha": [[[1.0]]], "beta": [[[1.0]]]}] * 2},
         "repeats the sequence"),
        ({"order": 0}, "'order' must be a positive integer, got 0"),
        ({"n_modes": True}, "'n_modes' must be a positive integer, got True"),
        ({"n_inputs": None}, "'n_inputs' must be a positive integer"),
        ({"order": 3}, r"models\[0\] has order 2 but the file's 'order' is 3"),
        ({"n_outputs": 2}, r"models\[0\] has n_outputs 1 but the file's 'n_outputs' is 2"),
        ({"n_modes": 1}, r"models\[\d\]: its sequence \[\d, \d\] names a mode beyond the file's n_modes 1"),
        ({"models": [{"sequence": [0, 1, 0], "alpha": [[[1.0]]] * 2, "beta": [[[1.0]]] * 2},
                     {"sequence": [0, 1], "alpha": [[[1.0]]] * 2, "beta": [[[1.0]]] * 2}]},
         r"models\[1\]: its sequence \[0, 1\] must have 3 modes, as the first model's \(order 2"),
        ({"models": [{"sequence": [0, 1.5], "alpha": [[[1.0]]] * 2, "beta": [[[1.0]]] * 2}]},
         r"models\[0\] is malformed"),
        ({"models": [{"sequence": [0, 1], "alpha": [[["0.5"]], [[1.0]]], "beta": [[[1.0]]] * 2}]},
         r"'models\[0\].alpha\[0\]' must hold only numbers, found '0.5'"),
        ({"models": [{"sequence": [0, 1], "alpha": [[[1.0]]] * 2, "beta": [[[True]], [[1.0]]]}]},
         r"'models\[0\].beta\[0\]' must hold only numbers, found True"),
        ({"models": [{"sequence": [0, 1], "alpha": [[[1.0], [2.0, 3.0]]] * 2, "beta": [[[1.0]]] * 2}]},
         r"models\[0\] is malformed"),
        ({"models": [{"sequence": [True, 1], "alpha": [[[1.0]]] * 2, "beta": [[[1.0]]] * 2}]},
         r"models\[0\] is malformed: 'sequence' must be a list of integer modes"),
        ({"format_version": True}, "format_version True is not supported"),
        ({"comment": "x"}, r"unknown entries \['comment'\]"),
    ],
)
def test_bad_models_files_are_refused(tmp_path, change, message):
    """Each change, with the checksum written again, is refused by the structural checks."""
    tms = transition_models(*[[np.array(m, float) for m in SPEC[k]] for k in ("A", "B")], np.array([[1.0, 0.0]]))
    doc = {**transition_models_to_dict(tms, n_modes=2), **change}
    doc["sha256"] = checksum({k: v for k, v in doc.items() if k != "sha256"})
    with pytest.raises(ModelFileError, match=message):
        read_transition_models(_write(tmp_path, doc, "m.json"))


def test_an_edited_models_file_fails_its_checksum_and_one_without_checksum_is_read(tmp_path):
    tms = transition_models(*[[np.array(m, float) for m in SPEC[k]] for k in ("A", "B")], np.array([[1.0, 0.0]]))
    doc = transition_models_to_dict(tms, n_modes=2)
    edited = json.loads(json.dumps(doc))
    edited["models"][0]["alpha"][0][0][0] += 1.0
    with pytest.raises(ModelFileError, match="m.json: transition models file checksum mismatch"):
        read_transition_models(_write(tmp_path, edited, "m.json"))
    older = {k: v for k, v in doc.items() if k != "sha256"}  # as written before files carried a checksum
    back = read_transition_models(_write(tmp_path, older, "old.json"))
    assert set(back) == set(tms)
    for seq, tm in tms.items():
        assert all(np.array_equal(a, b) for a, b in zip(back[seq].alpha, tm.alpha))


def test_an_empty_model_set_is_refused():
    with pytest.raises(DataError, match="at least one"):
        transition_models_to_dict({}, n_modes=1)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.9, 0.9), min_size=2, max_size=2), st.lists(st.floats(-2, 2), min_size=2, max_size=2))
def test_round_trip_keeps_every_coefficient(tmp_path_factory, a_diag, b):
    A = [np.array([[a_diag[0], 1.0], [0.3, 0.0]]), np.array([[a_diag[1], 1.0], [-0.2, 0.0]])]
    B = [np.array([[b[0]], [1.0]]), np.array([[b[1]], [0.5]])]
    C = np.array([[1.0, 0.0]])
    tms = transition_models(A, B, C)
    path = write_transition_models(tmp_path_factory.mktemp("rt") / "m.json", tms, n_modes=2)
    back = read_transition_models(path)
    for seq, tm in tms.items():
        np.testing.assert_array_equal(np.hstack(tm.alpha + tm.beta), np.hstack(back[seq].alpha + back[seq].beta))
