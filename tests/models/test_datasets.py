"""Cascaded Tanks loader: a small CSV written here, corrupt files, hash check, search order."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from pwaopt.datasets import (
    CASCADED_TANKS_FILE,
    DATA_ENV,
    DataNotFoundError,
    load_cascaded_tanks,
)
from pwaopt.exceptions import DataError

ROWS = [
    (3.25, 0.97, 5.20, 4.97),
    (3.24, 0.99, 5.21, 4.97),
    (3.23, 1.01, 5.22, 4.96),
]


def _write(path, rows=ROWS, ts="4", header='"uEst","uVal","yEst","yVal","Ts",'):
    lines = [header]
    for i, r in enumerate(rows):
        lines.append(",".join(str(v) for v in r) + "," + (ts if i == 0 else "") + ",")
    path.write_bytes(("\r\n".join(lines) + "\r\n\r\n").encode())
    return path


def test_small_csv(tmp_path):
    f = _write(tmp_path / CASCADED_TANKS_FILE)
    d = load_cascaded_tanks(f, sha256=None)
    np.testing.assert_array_equal(d.uEst, [3.25, 3.24, 3.23])
    np.testing.assert_array_equal(d.yVal, [4.97, 4.97, 4.96])
    assert d.ts == 4.0 and d.path == f
    assert d.sha256 == hashlib.sha256(f.read_bytes()).hexdigest()
    with pytest.raises(ValueError):
        d.uEst[0] = 1.0  # read-only arrays
    # a folder works too, and the right hash passes
    assert load_cascaded_tanks(tmp_path, sha256=d.sha256).uVal.shape == (3,)


def test_the_callers_arrays_stay_writable():
    from pathlib import Path

    from pwaopt.datasets import CascadedTanks

    u = np.arange(3.0)
    d = CascadedTanks(uEst=u, yEst=np.zeros(3), uVal=np.zeros(3), yVal=np.zeros(3), ts=4.0, path=Path("x"), sha256="")
    u[0] = 5.0  # the caller's array is not frozen, and the data set does not change with it
    assert d.uEst[0] == 0.0 and not d.uEst.flags.writeable


def test_wrong_hash(tmp_path):
    f = _write(tmp_path / CASCADED_TANKS_FILE)
    with pytest.raises(DataError, match="SHA-256"):
        load_cascaded_tanks(f)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"rows": [(3.2, "x", 5.2, 4.9), (3.2, 1.0, 5.2, 4.9)]}, "not a number"),
        ({"rows": [(3.2, 1.0, 5.2)] * 3}, "not a number"),
        ({"header": '"uEst","uVal","yEst","Ts"'}, "lacks the column"),
        ({"ts": ""}, "sampling time"),
        ({"rows": ROWS[:1]}, "at least 2"),
        ({"rows": [(3.2, 1.0, 5.2, float("nan"))] * 3}, "NaN"),
        ({"header": '"uEst","uEst","yEst","yVal","Ts",'}, r"repeats the column\(s\) \['uEst'\]"),
        ({"rows": [(3.2, 1.0, 5.2, 4.9, 7.0)] * 3}, "row 2 has 7 cells, more than the header's 6"),
    ],
)
def test_corrupt_files(tmp_path, kwargs, match):
    f = _write(tmp_path / "bad.csv", **kwargs)
    with pytest.raises(DataError, match=match):
        load_cascaded_tanks(f, sha256=None)


def test_binary_garbage(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(DataError):
        load_cascaded_tanks(f, sha256=None)


def test_missing(tmp_path, monkeypatch):
    with pytest.raises(DataNotFoundError, match="not found"):
        load_cascaded_tanks(tmp_path / "nothing.csv")
    with pytest.raises(FileNotFoundError):
        load_cascaded_tanks(tmp_path)
    # the environment variable is searched
    sub = tmp_path / "data"
    sub.mkdir()
    _write(sub / CASCADED_TANKS_FILE)
    monkeypatch.setenv(DATA_ENV, str(sub))
    monkeypatch.chdir(tmp_path)
    assert load_cascaded_tanks(sha256=None).path == sub / CASCADED_TANKS_FILE


def test_tanks_study_without_data(tmp_path, monkeypatch):
    from pwaopt import studies

    empty = tmp_path / "empty"
    empty.mkdir()
    doc = studies.run_study("tanks", tmp_path / "out", quick=True, data_dir=empty)
    assert doc["table"][0]["model"] == "data not found"
    assert any("not available" in n for n in doc["notes"])
    (empty / CASCADED_TANKS_FILE).write_text("uEst,uVal\n1,2\n")  # present but unusable: said so
    doc = studies.run_study("tanks", tmp_path / "out2", quick=True, data_dir=empty)
    assert doc["table"][0]["model"] == "data unusable"
    assert any("the file is unusable" in n for n in doc["notes"])
