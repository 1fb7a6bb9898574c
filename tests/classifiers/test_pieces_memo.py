"""The memo of pairwise hyperplanes (``_pieces.separating_hyperplane``): same data, same answer, without an LP."""

from __future__ import annotations

import numpy as np
import pytest

from pwaopt.classifiers import _pieces


@pytest.fixture
def counted(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    calls: list[int] = []
    orig = _pieces.binary_rlp

    def counting(*args: object) -> tuple[np.ndarray, float]:
        calls.append(1)
        return orig(*args)

    monkeypatch.setattr(_pieces, "binary_rlp", counting)
    monkeypatch.setattr(_pieces, "_RECENT", type(_pieces._RECENT)())
    return calls


def _data(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    Z = rng.normal(size=(300, 2))
    sign = np.where(Z @ np.array([1.0, 0.4]) + 0.2 * rng.normal(size=300) > 0, 1.0, -1.0)
    return Z, sign, rng.random(300) + 0.1


def test_repeated_lp_is_answered_from_the_memo(counted: list[int]) -> None:
    Z, sign, cost = _data(0)
    first = _pieces.separating_hyperplane(Z, sign, cost, 1e-3)
    again = _pieces.separating_hyperplane(Z.copy(), sign.copy(), cost.copy(), 1e-3)
    assert len(counted) == 1
    assert np.array_equal(first[0], again[0]) and first[1] == again[1]
    again[0][:] = 0.0  # the caller's copy: the memo keeps its own
    assert np.array_equal(_pieces.separating_hyperplane(Z, sign, cost, 1e-3)[0], first[0])


def test_other_data_is_another_lp(counted: list[int]) -> None:
    Z, sign, cost = _data(1)
    base = _pieces.separating_hyperplane(Z, sign, cost, 1e-3)
    cost2 = cost.copy()
    cost2[7] *= 1.5
    for args in ((Z, sign, cost2, 1e-3), (Z, sign, cost, 2e-3), (Z[:, ::-1].copy(), sign, cost, 1e-3)):
        _pieces.separating_hyperplane(*args)
    assert len(counted) == 4
    _pieces._RECENT.clear()
    fresh = _pieces.separating_hyperplane(Z, sign, cost, 1e-3)
    assert np.array_equal(fresh[0], base[0]) and fresh[1] == base[1]


def test_memo_is_bounded(counted: list[int], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_pieces, "_RECENT_SIZE", 3)
    Z, sign, cost = _data(2)
    for k in range(5):
        _pieces.separating_hyperplane(Z, sign, cost, 1e-3 * (k + 1))
    assert len(_pieces._RECENT) == 3
    _pieces.separating_hyperplane(Z, sign, cost, 1e-3)  # the oldest was dropped: solved again
    assert len(counted) == 6
