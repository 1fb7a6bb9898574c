"""Early stopping of IPOPT on a held-out record (used by :func:`pwaopt.pwarx.refine.refine`).

:class:`Monitor` is an IPOPT iteration callback that scores every iterate on
the held-out record and keeps the best admissible one; :func:`heldout_cost_function`
builds that score as a CasADi function of the parameter vector.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from pwaopt.pwarx.smooth import SmoothPWARX

__all__ = ["Monitor", "finite", "heldout_cost_function"]


class Monitor(ca.Callback):
    """IPOPT iteration callback: scores every iterate on the held-out record (early stopping).

    ``score(x)`` returns ``(training cost, held-out cost)`` of the iterate ``x``;
    the best admissible iterate (training cost not above ``train_limit``) is kept.
    Returns 1 (IPOPT stops, ``User_Requested_Stop``) after ``patience``
    iterations without a held-out improvement; the start (IPOPT's iteration
    0, the first call) is scored but not counted as one, so ``patience = P``
    lets IPOPT take at least P steps.
    """

    def __init__(self, n_x: int, n_g: int, score: Any, train_limit: float, val_start: float,
                 patience: int | None) -> None:
        ca.Callback.__init__(self)
        self._n_x, self._n_g = n_x, n_g
        self._score = score
        self.train_limit = train_limit
        self.patience = patience
        self.reset(val_start)
        self.construct("refine_monitor", {})

    def reset(self, val_start: float) -> None:
        self.history: list[float] = []
        self.best_val = val_start
        self.best_x: np.ndarray | None = None
        self.best_iter = -1
        self.since_best = 0
        self.stopped = False

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self._n_x)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self._n_g)
        return ca.Sparsity(0, 0)

    def eval(self, arg: list[Any]) -> list[Any]:
        x = np.asarray(arg[0], dtype=float).ravel()
        train, val = self._score(x)
        self.history.append(val)
        if train <= self.train_limit and val < self.best_val:
            self.best_val, self.best_x, self.best_iter = val, x.copy(), len(self.history) - 1
            self.since_best = 0
        elif len(self.history) > 1:
            self.since_best += 1
        if self.patience is not None and self.since_best >= self.patience:
            self.stopped = True
            return [1]
        return [0]


def heldout_cost_function(smooth: SmoothPWARX, u: np.ndarray, y: np.ndarray) -> ca.Function:
    """``Function([p], [mean squared free-run error over t >= n0])`` of a record, run from its measured start."""
    n0 = smooth.n_start
    F = smooth.simulator(y.shape[0] - n0)
    p = ca.MX.sym("p", smooth.n_parameters)
    _, Ys = F(ca.DM(smooth.initial_state(y[:n0])), ca.DM(smooth.u_lag_matrix(u)), p)
    return ca.Function("heldout", [p], [ca.sumsqr(Ys.T - ca.DM(y[n0:])) / (y.shape[0] - n0)])


def finite(value: Any) -> float:
    v = float(np.asarray(value, dtype=float).reshape(-1)[0])
    return v if np.isfinite(v) else float("inf")
