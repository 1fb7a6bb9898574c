"""The model-file codec: load_model's dispatch on "format", kinds=, round trips, refused files, the one JSON reader."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pwaopt as po
from pwaopt.exceptions import DataError, ModelFileError
from pwaopt.io import read_json
from pwaopt.pwarx import PWARX, SmoothPWARX
from pwaopt.pwarx.model_file import (
    FILE_FORMAT,
    FORMATS,
    SMOOTH_FILE_FORMAT,
    checksum,
    load_model,
)

#: The refusal of cli._load_model today, which load_model(kinds=("pwarx",)) must keep word for word.
SMOOTH_REFUSAL = (
    "this is a SmoothPWARX model (of 'pwaopt refine'), this command needs a PWARX model: "
    "write the refined model's hard limit with 'pwaopt refine --hard OUT_HARD.json'"
)
THETA = np.array([[0.5, 1.0, 0.2], [-0.4, 0.8, -0.1]])
W = np.array([[-2.0], [2.0]])
B = np.array([0.0, 0.0])


@pytest.fixture(scope="module")
def fitted() -> PWARX:
    plant = po.models.get("pwa2")
    u = po.signals.uniform(600, -13.0, 13.0, random_state=0)
    return PWARX(n_models=2, na=4, nb=4, method=po.LHM(n_init=2), classifier="logistic", refinement="none",
                 random_state=0).fit(u, plant.simulate(u))


@pytest.fixture
def files(tmp_path, fitted) -> dict:
    hard, smooth = tmp_path / "hard.json", tmp_path / "smooth.json"
    fitted.save(hard)
    SmoothPWARX.from_pwarx(fitted, 0.5).save(smooth)
    return {"hard": hard, "smooth": smooth}


def _rewrite(path, doc, *, rehash: bool = True) -> None:
    if rehash:
        doc["sha256"] = checksum({k: v for k, v in doc.items() if k != "sha256"})
    path.write_text(json.dumps(doc))


# ------------------------------------------------------------------ round trips and dispatch
def test_pwarx_round_trip_through_load_model(files, fitted):
    model = load_model(files["hard"])
    assert type(model) is PWARX
    np.testing.assert_array_equal(model.theta_, fitted.theta_)
    u = po.signals.input_3_23(120)
    y = po.models.get("pwa2").simulate(u)
    np.testing.assert_array_equal(model.predict(u, y), fitted.predict(u, y))
    np.testing.assert_array_equal(model.simulate(u, y[:4]), fitted.simulate(u, y[:4]))
    assert model.divergence_bound_ == fitted.divergence_bound_
    assert po.load_model is load_model  # the public name


def test_smooth_round_trip_through_load_model(files, fitted):
    model = load_model(files["smooth"])
    assert type(model) is SmoothPWARX and model.temperature == 0.5
    np.testing.assert_array_equal(model.theta_, fitted.theta_)
    u = po.signals.input_3_23(120)
    start = SmoothPWARX.from_pwarx(fitted, 0.5)
    np.testing.assert_array_equal(model.simulate(u, np.zeros(4)), start.simulate(u, np.zeros(4)))
    assert type(SmoothPWARX.load(files["smooth"])) is SmoothPWARX


def test_format_table_binds_every_format_to_its_class():
    assert {FILE_FORMAT: PWARX, SMOOTH_FILE_FORMAT: SmoothPWARX} == {
        name: cls for cls in (PWARX, SmoothPWARX) for name in FORMATS if cls.file_format == name
    }
    assert {f.kind for f in FORMATS.values()} == {"pwarx", "smooth"}


def test_method_object_is_recorded_by_name_and_options(files, fitted):
    doc = json.loads(files["hard"].read_text())
    assert doc["params"]["method"] == "lhm" and doc["params"]["method_options"] == {"n_init": 2}
    back = load_model(files["hard"])
    assert back.method == "lhm" and back.method_options == {"n_init": 2}
    assert back.get_params(deep=False) == {**fitted.get_params(deep=False), "method": "lhm",
                                           "method_options": {"n_init": 2}}  # classifier_options None, as given


def test_classifier_object_settings_survive_a_refit_after_loading(tmp_path):
    u = po.signals.uniform(300, -2.0, 2.0, random_state=0)
    y = po.models.get("nl2").simulate(u)
    m = PWARX(n_models=2, classifier=po.classifiers.get("svm", C=7.0), classifier_options={"tol": 1e-4},
              refinement="none", random_state=0).fit(u, y)
    m.save(tmp_path / "m.json")
    back = PWARX.load(tmp_path / "m.json")
    assert back.classifier == "svm" and back.classifier_options["C"] == 7.0  # the kind's default (1.0) before
    assert back.classifier_options["tol"] == 1e-4  # the PWARX's own options win over the object's
    refit = PWARX(**back.get_params(deep=False)).fit(u, y)
    np.testing.assert_array_equal(refit.predict(u, y), m.predict(u, y))


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False, width=64), min_size=6, max_size=6),
       st.floats(1e-3, 1e3))
def test_any_parameters_round_trip_exactly(tmp_path_factory, values, tau):
    path = tmp_path_factory.mktemp("prop") / "m.json"
    hard = PWARX.from_parts(np.reshape(values, (2, 3)), (W, B), 1, 1, "modified")
    SmoothPWARX.from_pwarx(hard, tau).save(path)
    back = load_model(path)
    np.testing.assert_array_equal(back.theta_, hard.theta_)
    assert back.temperature == tau
    np.testing.assert_array_equal(back.parameters(), SmoothPWARX.from_pwarx(hard, tau).parameters())


# ------------------------------------------------------------------ kinds=
def test_kinds_refuses_a_smooth_file_with_the_cli_advice(files):
    with pytest.raises(ModelFileError) as info:
        load_model(files["smooth"], kinds=("pwarx",))
    assert str(info.value) == f"{files['smooth']}: {SMOOTH_REFUSAL}"
    assert type(load_model(files["hard"], kinds=("pwarx",))) is PWARX
    assert type(load_model(files["smooth"], kinds=("pwarx", "smooth"))) is SmoothPWARX


def test_kinds_refuses_a_hard_file_where_a_smooth_model_is_needed(files):
    with pytest.raises(ModelFileError, match="this is a PWARX model, this command needs a SmoothPWARX model"):
        load_model(files["hard"], kinds=("smooth",))


@pytest.mark.parametrize(("kinds", "error"), [("pwarx", TypeError), (("hard",), ValueError), ((), ValueError),
                                              (3, TypeError)])
def test_bad_kinds(files, kinds, error):
    with pytest.raises(error, match="kinds"):
        load_model(files["hard"], kinds=kinds)


# ------------------------------------------------------------------ refused files
def test_missing_file_names_it(tmp_path):
    path = tmp_path / "nowhere.json"
    with pytest.raises(FileNotFoundError, match="nowhere.json: no such file"):
        load_model(path)
    with pytest.raises(FileNotFoundError, match="nowhere.json"):
        PWARX.load(path)


def test_path_must_be_a_path():
    with pytest.raises(TypeError, match="path"):
        load_model(3)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('{"format": "pwaopt.PWARX",\n "format_version": ', "not valid JSON .* at line 2 column"),
        ('{"format": "pwaopt.PWARX", "format": "pwaopt.SmoothPWARX"}', "repeats the key 'format'"),
        ('{"format": "pwaopt.PWARX", "n_u": NaN}', "non-finite constant NaN"),
        ('{"format": "pwaopt.PWARX", "n_u": -Infinity}', "non-finite constant -Infinity"),
        ("[1, 2]", "must hold a JSON object, got list"),
        ('{"format": "pwaopt.ARX"}', "unknown model file format 'pwaopt.ARX'"),
        ("{}", "unknown model file format None"),
    ],
)
def test_corrupt_files_are_refused_with_the_path(tmp_path, text, match):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ModelFileError, match=match) as info:
        load_model(path)
    assert str(info.value).startswith(str(path))


def test_not_utf8_is_refused(tmp_path):
    path = tmp_path / "bad.json"
    path.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ModelFileError, match="not UTF-8"):
        load_model(path)


@pytest.mark.parametrize("which", ["hard", "smooth"])
def test_checksum_mismatch_is_refused(files, which):
    path = files[which]
    doc = json.loads(path.read_text())
    if which == "hard":
        doc["theta"][0][0] += 1e-12
    else:
        doc["temperature"] = 0.75
    _rewrite(path, doc, rehash=False)
    with pytest.raises(ModelFileError, match="checksum mismatch") as info:
        load_model(path)
    assert str(info.value).startswith(str(path))


def test_tampered_embedded_document_is_refused(files):
    doc = json.loads(files["smooth"].read_text())
    doc["pwarx"]["theta"][0][0] += 1.0  # the envelope's checksum is recomputed, the embedded one is not
    _rewrite(files["smooth"], doc)
    with pytest.raises(ModelFileError, match="PWARX model file checksum mismatch"):
        load_model(files["smooth"])


@pytest.mark.parametrize("which", ["hard", "smooth"])
def test_unknown_version_is_refused(files, which):
    doc = json.loads(files[which].read_text())
    doc["format_version"] = 99
    _rewrite(files[which], doc)
    with pytest.raises(ModelFileError, match="format_version 99"):
        load_model(files[which])


def test_class_loaders_go_through_the_codec(files):
    with pytest.raises(ModelFileError, match="not a PWARX model file") as info:
        PWARX.load(files["smooth"])
    assert str(info.value).startswith(str(files["smooth"]))
    with pytest.raises(ModelFileError, match="temperature"):
        SmoothPWARX.load(files["hard"])
    assert SmoothPWARX.load(files["hard"], temperature=0.25).temperature == 0.25


# ------------------------------------------------------------------ the one JSON reader
def test_read_json_of_data_files_keeps_its_contract(tmp_path):
    path = tmp_path / "spec.json"
    path.write_text('{"A": 1, "B": 2}')
    assert read_json(path, keys=("A", "B")) == {"A": 1, "B": 2}
    with pytest.raises(DataError, match="lacks key"):
        read_json(path, what="system description", keys=("A", "C"))
    path.write_text('{"A": 1, "A": 2}')
    with pytest.raises(DataError, match="repeats the key 'A'"):
        read_json(path)
    path.write_text('\ufeff{"A": Infinity}')
    with pytest.raises(DataError, match="non-finite constant Infinity"):
        read_json(path)
    path.write_text('{"A": [[1e400, 1], [0, -1e999]]}')  # float() would make them inf
    with pytest.raises(DataError, match="holds the number 1e400, beyond the range of a 64-bit float"):
        read_json(path)
    path.write_text('{"A": 1.7e308, "B": 5e-324}')  # the largest and the smallest are numbers
    assert read_json(path) == {"A": 1.7e308, "B": 5e-324}
    with pytest.raises(DataError, match="is a folder"):
        read_json(tmp_path)


def test_a_deeply_nested_file_is_refused_naming_it(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 200_000)  # json's RecursionError went up as a traceback
    with pytest.raises(ModelFileError, match="deep.json: the model file is nested too deeply"):
        load_model(path)


# ------------------------------------------------------------------ what a file keeps (persistence audit, 2026-12-22)
@pytest.fixture(scope="module")
def joint_model() -> tuple[PWARX, np.ndarray, np.ndarray]:
    """A PWARX whose joint refinement moved theta away from the first step's."""
    plant = po.models.get("pwa2")
    u = po.signals.uniform(400, -13.0, 13.0, random_state=1)
    y = plant.simulate(u) + 0.05 * np.random.default_rng(1).standard_normal(400)
    model = PWARX(n_models=2, na=2, nb=2, classifier="pairwise", stable_margin=0.05,
                  refinement_options={"max_iter": 3}, random_state=0).fit(u, y)
    assert not np.array_equal(model.fit_.theta, model.theta_)
    return model, u, y


def test_the_first_steps_theta_survives_a_round_trip(tmp_path, joint_model):
    model = joint_model[0]
    model.save(tmp_path / "m.json")
    back = PWARX.load(tmp_path / "m.json")
    np.testing.assert_array_equal(back.fit_.theta, model.fit_.theta)
    np.testing.assert_array_equal(back.theta_, model.theta_)
    two_step = PWARX(n_models=2, na=2, nb=2, classifier="logistic", refinement="none", random_state=0).fit(
        *joint_model[1:])
    assert "theta" not in two_step.to_dict()["fit"]  # written only where the refinement moved theta


def test_the_hard_limit_of_a_smooth_model_keeps_the_pipeline(tmp_path, joint_model):
    model = joint_model[0]
    want = {k: model.get_params()[k] for k in ("refinement", "refinement_options", "stable_margin", "classifier")}
    smooth = SmoothPWARX.from_pwarx(model, 0.5)
    smooth.save(tmp_path / "s.json")
    for hard in (smooth.to_pwarx(), SmoothPWARX.load(tmp_path / "s.json").to_pwarx(),
                 smooth.with_temperature(0.2).to_pwarx()):
        assert {k: hard.get_params()[k] for k in want} == want
    with pytest.raises(ValueError, match="not PWARX parameters"):
        SmoothPWARX(smooth.theta_, smooth.classifier_, 2, 2, pwarx_params={"bogus": 1})


def test_a_classifier_objects_own_seed_is_saved_for_a_refit(tmp_path):
    plant = po.models.get("pwa2")
    u = po.signals.uniform(300, -13.0, 13.0, random_state=0)
    y = plant.simulate(u)
    clf = po.classifiers.get("mlp", hidden_layer_sizes=(5,), max_iter=50, random_state=123)
    model = PWARX(n_models=2, na=2, nb=2, classifier=clf, refinement="none", random_state=0)
    with pytest.warns(Warning):  # the small network stops at its iteration limit
        model.fit(u, y)
    model.save(tmp_path / "m.json")
    back = PWARX.load(tmp_path / "m.json")
    assert back.to_dict()["params"]["classifier_random_state"] == 123
    with pytest.warns(Warning):
        a = clone_fit(model, u, y)
    with pytest.warns(Warning):
        b = clone_fit(back, u, y)
    np.testing.assert_array_equal(a.classifier_.score_weights_, b.classifier_.score_weights_)


def clone_fit(model: PWARX, u: np.ndarray, y: np.ndarray) -> PWARX:
    from sklearn.base import clone

    return clone(model).fit(u, y)


@pytest.mark.parametrize(("change", "error", "match"), [
    ({"refinement": "none"}, ModelFileError, "cannot be saved: its parameters are invalid.*refinement='joint'"),
    ({"classifier_options": {"bogus": 1}}, ModelFileError, "cannot be saved.*bogus"),
    ({"random_state": -5}, ModelFileError, "cannot be saved.*non-negative"),
])
def test_save_refuses_parameters_that_load_would_refuse(tmp_path, joint_model, change, error, match):
    from sklearn.base import clone

    model = clone(joint_model[0])
    model.__dict__.update({k: v for k, v in joint_model[0].__dict__.items() if k.endswith("_")})
    model.set_params(**change)
    with pytest.raises(error, match=match):
        model.save(tmp_path / "m.json")
    assert not (tmp_path / "m.json").exists()


@pytest.mark.parametrize("fmt", [["pwaopt.PWARX"], {"a": 1}, 3])
def test_a_format_that_is_not_text_is_refused(tmp_path, files, fmt):
    doc = json.loads(files["hard"].read_text())
    doc["format"] = fmt
    _rewrite(files["hard"], doc)
    with pytest.raises(ModelFileError, match="unknown model file format"):
        load_model(files["hard"])


@pytest.mark.parametrize(("edit", "match"), [
    (lambda d: d["params"]["classifier_options"].update(bogus=1), "bogus"),
    (lambda d: d["params"].update(random_state=-5), "non-negative"),
    (lambda d: d["params"].update(classifier_random_state=-1), "classifier_random_state"),
])
def test_settings_a_refit_would_refuse_are_refused_at_load(files, edit, match):
    doc = json.loads(files["hard"].read_text())
    edit(doc)
    _rewrite(files["hard"], doc)
    with pytest.raises(ModelFileError, match=match):
        load_model(files["hard"])


def test_an_mlp_whose_layers_disagree_with_its_hyperparameters_is_refused(tmp_path):
    plant = po.models.get("pwa2")
    u = po.signals.uniform(300, -13.0, 13.0, random_state=0)
    with pytest.warns(Warning):
        model = PWARX(n_models=2, na=2, nb=2, classifier="mlp", classifier_options={"hidden_layer_sizes": [4],
                      "max_iter": 30}, refinement="none", random_state=0).fit(u, plant.simulate(u))
    doc = model.to_dict()
    doc["classifier"]["params"]["hidden_layer_sizes"] = [5]
    _rewrite(tmp_path / "m.json", doc)
    with pytest.raises(ModelFileError, match=r"network \(\(4,\), 'tanh'\) is not the one"):
        PWARX.load(tmp_path / "m.json")


def test_softmax_weights_stay_finite_at_a_subnormal_temperature():
    from pwaopt.pwarx.smooth import softmax_weights

    np.testing.assert_array_equal(softmax_weights([[1.0, 2.0], [3.0, 3.0], [1e300, -1e300]], 1e-310),
                                  [[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])
    np.testing.assert_allclose(softmax_weights([[0.0, np.log(3.0)]], 1.0), [[0.25, 0.75]])


def test_a_generator_seed_is_left_out_of_the_file_with_a_warning(tmp_path):
    plant = po.models.get("pwa2")
    u = po.signals.uniform(300, -13.0, 13.0, random_state=0)
    model = PWARX(n_models=2, na=2, nb=2, classifier="logistic", refinement="none", method=po.LHM(max_iter=300),
                  random_state=np.random.default_rng(0)).fit(u, plant.simulate(u))
    with pytest.warns(UserWarning, match="random_state is a Generator, which has no JSON form"):
        model.save(tmp_path / "m.json")
    assert PWARX.load(tmp_path / "m.json").random_state is None
