"""Shared pieces of the predictive controllers: the hard PWARX model over a horizon.

The model (thesis (4.1)-(4.8), in pwaopt's order convention)::

    x(t)  = [y(t), ..., y(t-na+1), u(t), ..., u(t-nb+1)]          (4.2)
    y(t+1) = theta_s^T [x(t); 1]   where s = sigma(t) = h(c(t))     (4.7), (4.8)

with ``c(t) = x(t)`` (Classifier I) or ``x~(t)`` (Classifier II, (4.4)).
Over a horizon of H steps the regressor at step k (time t + k) mixes
measured values (outputs up to y(t), inputs up to u(t-1)) with predicted
outputs y(t+1..t+k) and decided inputs u(t..t+k).  :class:`HardModel` reads a
fitted :class:`pwaopt.PWARX` once and simulates, scores and bounds plans;
:class:`StepData` is what one controller step knows.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt._validation import check_int, check_limit
from pwaopt.control._scores import FastScores
from pwaopt.control.checks import check_model
from pwaopt.exceptions import DataError

__all__ = [
    "HardModel",
    "Solution",
    "StepData",
    "check_preview",
    "horizon_reference",
    "check_y_bounds",
    "interval_affine",
    "objective",
    "polyhedral_pieces",
]


@dataclass(frozen=True)
class StepData:
    """What the controller knows at time t.

    Attributes
    ----------
    y_lags : ndarray of shape (na,)
        ``y(t), ..., y(t-na+1)``.
    u_lags : ndarray of shape (max(nb-1, 0), n_u)
        ``u(t-1), ..., u(t-nb+1)``.
    u_prev : ndarray of shape (n_u,) or None
        ``u(t-1)`` when known (rate limit and increment weight need it).
    ref : ndarray of shape (H,)
        ``r(t+1), ..., r(t+H)``.
    d : float, default 0.0
        Disturbance added to every predicted output, ``y(t+k+1) = theta^T phi(t+k) + d``
        (0 unless the controller estimates one).
    """

    y_lags: np.ndarray
    u_lags: np.ndarray
    u_prev: np.ndarray | None
    ref: np.ndarray
    d: float = 0.0


@dataclass
class Solution:
    """A backend's answer for one step (internal)."""

    u_plan: np.ndarray  # (H, n_u)
    cost: float
    success: bool
    optimal: bool
    gap: float
    status: str
    n_solves: int = 0
    modes: np.ndarray | None = None  # (H,) when the backend fixes them
    pieces: np.ndarray | None = None  # (H,) region pieces (enumeration's warm start)


def interval_affine(w: np.ndarray, c: float, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """Range ``[min, max]`` of ``w @ z + c`` over the box ``lo <= z <= hi`` (interval arithmetic)."""
    mid = 0.5 * (lo + hi)
    rad = 0.5 * (hi - lo)
    centre = float(w @ mid) + c
    spread = float(np.abs(w) @ rad)
    return centre - spread, centre + spread


class HardModel:
    """A fitted hard PWARX model read once for horizon computations.

    Parameters
    ----------
    model : pwaopt.PWARX
        Fitted model (``theta_``, ``classifier_``, ``na``, ``nb``, ``regressor``).

    Attributes
    ----------
    theta : ndarray (N, na + nb n_u + 1)
    na, nb, n_u, n_modes : int
    regressor : str
    classifier_index : ndarray of int
        Positions of the classifier input c(t) in x(t).
    """

    def __init__(self, model: Any) -> None:
        theta, classifier, na, nb, regressor, n_u = check_model(model)
        self.model = model
        self.theta = theta
        self.classifier = classifier
        self.na, self.nb, self.n_u = na, nb, n_u
        self.regressor = regressor
        self.n_modes = int(theta.shape[0])
        self.n_x = na + nb * n_u
        if regressor == "standard":
            self.classifier_index = np.arange(self.n_x)
        else:  # x~(t): x(t) without u(t)
            self.classifier_index = np.concatenate((np.arange(na), np.arange(na + n_u, self.n_x)))
        self.fast = FastScores(classifier)

    # ------------------------------------------------------------ regressors
    def regressor_at(self, k: int, y_lags: np.ndarray, u_lags: np.ndarray, y_pred: np.ndarray,
                     u_plan: np.ndarray) -> np.ndarray:
        """x(t+k) from measurements, predictions ``y_pred[j] = y(t+1+j)`` and ``u_plan[j] = u(t+j)``."""
        x = np.empty(self.n_x)
        for i in range(self.na):
            j = k - i  # y(t + j)
            x[i] = y_pred[j - 1] if j >= 1 else y_lags[-j]
        for i in range(self.nb):
            j = k - i  # u(t + j)
            x[self.na + i * self.n_u: self.na + (i + 1) * self.n_u] = u_plan[j] if j >= 0 else u_lags[-j - 1]
        return x

    def simulate(self, data: StepData, u_plan: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted outputs y(t+1..t+H) and modes sigma(t..t+H-1) of a plan, by (4.7)-(4.8)."""
        H = u_plan.shape[0]
        y = np.empty(H)
        modes = np.empty(H, dtype=int)
        for k in range(H):
            x = self.regressor_at(k, data.y_lags, data.u_lags, y, u_plan)
            s = self.fast.predict1(x[self.classifier_index])
            modes[k] = s
            y[k] = float(self.theta[s, :-1] @ x + self.theta[s, -1]) + data.d
        return y, modes

    def margins(self, data: StepData, u_plan: np.ndarray, margin: float) -> np.ndarray:
        """``score_sigma - max_{j != sigma} score_j - margin`` along a plan (>= 0 where the mode is clear)."""
        H = u_plan.shape[0]
        y = np.empty(H)
        out = np.empty(H)
        for k in range(H):
            x = self.regressor_at(k, data.y_lags, data.u_lags, y, u_plan)
            sc = self.fast.scores1(x[self.classifier_index])
            s = int(np.argmax(sc))
            other = np.delete(sc, s)
            out[k] = np.inf if other.size == 0 else float(sc[s] - other.max() - margin)
            y[k] = float(self.theta[s, :-1] @ x + self.theta[s, -1]) + data.d
        return out

    # ------------------------------------------------------------ bounds
    def reachable_inputs(self, data: StepData, lo: np.ndarray, hi: np.ndarray, rate: np.ndarray | None,
                         H: int) -> tuple[np.ndarray, np.ndarray]:
        """Boxes of u(t+k), k < H: the bounds, intersected with what the rate limit lets u(t-1) reach."""
        ulo = np.tile(lo, (H, 1))
        uhi = np.tile(hi, (H, 1))
        if rate is not None and data.u_prev is not None:
            steps = np.arange(1, H + 1)[:, None]
            ulo = np.maximum(ulo, data.u_prev - steps * rate)
            uhi = np.minimum(uhi, data.u_prev + steps * rate)
        return ulo, uhi

    def regressor_box(self, k: int, data: StepData, ylo: np.ndarray, yhi: np.ndarray, ulo: np.ndarray,
                      uhi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Box of x(t+k) given the output intervals of earlier steps and the input boxes."""
        xl = np.empty(self.n_x)
        xh = np.empty(self.n_x)
        for i in range(self.na):
            j = k - i
            if j >= 1:
                xl[i], xh[i] = ylo[j - 1], yhi[j - 1]
            else:
                xl[i] = xh[i] = data.y_lags[-j]
        for i in range(self.nb):
            j = k - i
            sl = slice(self.na + i * self.n_u, self.na + (i + 1) * self.n_u)
            if j >= 0:
                xl[sl], xh[sl] = ulo[j], uhi[j]
            else:
                xl[sl] = xh[sl] = data.u_lags[-j - 1]
        return xl, xh


def has_polyhedral_regions(classifier: Any) -> bool:
    """Whether the classifier's regions are polyhedra that ``regions()`` exports (the exact solvers need them)."""
    is_poly = getattr(classifier, "is_polyhedral", getattr(classifier, "is_linear", False))
    return bool(is_poly) and callable(getattr(classifier, "regions", None))


def polyhedral_pieces(classifier: Any, solver: str) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """``[(mode, G, g), ...]``: the polyhedral pieces of the classifier's regions.

    Raises
    ------
    TypeError
        If the classifier has no polyhedral regions; the message names what to use.
    """
    if not has_polyhedral_regions(classifier):
        kind = getattr(classifier, "kind", type(classifier).__name__)
        raise TypeError(
            f"solver={solver!r} needs a model whose classifier has polyhedral regions (classifier.regions()); "
            f"this model's classifier is {kind!r}, whose regions are not polyhedra. Use solver='ipopt', "
            "'fatrop' or 'sqp' (smooth NLP on the softmax-gated model), or identify the model with a "
            "polyhedral classifier (PWARX(classifier='logistic') or 'linear-svm')"
        )
    pieces = []
    for s, plist in enumerate(classifier.regions()):
        for G, g in plist:
            G = np.atleast_2d(np.asarray(G, dtype=float))
            g = np.asarray(g, dtype=float).reshape(-1)
            pieces.append((s, G.reshape(g.size, -1) if g.size else np.zeros((0, classifier.n_features_in_)), g))
    if not pieces:
        raise ValueError("the classifier's regions() returned no pieces: the model has no active mode")
    return pieces


def objective(cost: str, q: float, lam: float, rho: float, y: np.ndarray, ref: np.ndarray, plan: np.ndarray,
               u_prev: np.ndarray | None) -> float:
    du = np.diff(plan, axis=0)
    if u_prev is not None:
        du = np.vstack((plan[:1] - u_prev, du))
    e = y - ref
    if cost == "1-norm":
        return float(q * np.abs(e).sum() + lam * np.abs(plan).sum() + rho * np.abs(du).sum())
    return float(q * e @ e + lam * np.sum(plan * plan) + rho * np.sum(du * du))


def check_horizon(horizon: Any, max_horizon: Any) -> int:
    """``horizon`` as an int in ``1 .. max_horizon`` (a SizeLimitError above, naming ``max_horizon=``)."""
    horizon = check_int(horizon, "horizon", minimum=1)
    check_limit(horizon, check_int(max_horizon, "max_horizon", minimum=1), f"horizon={horizon}",
                "max_horizon= (the problem grows with the horizon: variables, binaries, mode sequences)")
    return horizon


def check_y_bounds(y_bounds: Any) -> tuple[float, float] | None:
    if y_bounds is None:
        return None
    try:
        lo, hi = (float(v) for v in y_bounds)
    except (TypeError, ValueError):
        raise ValueError(f"y_bounds must be a pair (lower, upper), got {y_bounds!r}") from None
    if np.isnan(lo) or np.isnan(hi):
        raise DataError("y_bounds holds NaN")
    if lo > hi:
        raise ValueError(f"y_bounds: lower must be <= upper, got {lo} and {hi}")
    if lo == np.inf or hi == -np.inf:
        raise ValueError(f"y_bounds: no output lies in ({lo}, {hi}); use -inf / inf for a side without a bound")
    return lo, hi


def check_preview(preview: Any) -> np.ndarray:
    r = np.asarray(preview, dtype=float)
    if r.ndim == 2 and r.shape[1] == 1:
        r = r[:, 0]
    if r.ndim != 1 or r.size < 1:
        raise DataError(f"preview must be a reference of shape (T,), got shape {np.shape(preview)}")
    if not np.all(np.isfinite(r)):
        raise DataError("preview holds NaN or inf")
    return r.copy()


def horizon_reference(r_next: Any, horizon: int, t: int, preview: np.ndarray | None) -> np.ndarray:
    """The references r(t+1..t+H) of a predictive controller's step ``t``.

    Without a preview: ``r_next`` (a number or the first values of the
    horizon), its last value held to fill H.  With a preview (the run's whole
    reference, :func:`check_preview`): its samples t+1..t+H (the last one held
    beyond its end), after checking that ``r_next`` is ``preview[t+1]``, so a
    preview out of step with the run, or shorter than it, is refused.
    """
    if isinstance(r_next, numbers.Real):
        r = np.array([float(r_next)])
    else:
        r = np.asarray(r_next, dtype=float).reshape(-1)
        if r.size < 1:
            raise DataError("r_next must hold at least r(t+1)")
    if not np.all(np.isfinite(r)):
        raise DataError(f"r_next must be finite, got {r_next!r}")
    if preview is None:
        return r[:horizon].copy() if r.size >= horizon else np.concatenate((r, np.full(horizon - r.size, r[-1])))
    idx = np.minimum(t + 1 + np.arange(horizon), preview.size - 1)
    out = preview[idx]
    if abs(out[0] - r[0]) > 1e-9 * max(1.0, abs(r[0])):
        if t + 1 >= preview.size:  # past the preview's end (closed_loop's last step repeats r(T-1))
            raise DataError(f"the preview holds {preview.size} samples but the run needs r({t + 1}) "
                            f"= {r[0]!r}: give the run's whole reference as preview")
        if 0 <= t < preview.size and abs(preview[t] - r[0]) <= 1e-9 * max(1.0, abs(r[0])):
            raise DataError(
                f"r_next={float(r[0])!r} repeats r({t}): either the run ends here (closed_loop's last step repeats "
                f"r(T-1)) while the preview goes on ({preview.size} samples: give the run's own reference as "
                "preview), or the caller is one step late (call reset() before a new run)"
            )
        raise DataError(
            f"r_next={r[0]!r} does not match preview[{int(idx[0])}]={out[0]!r}: the preview is out of "
            "step with the run (call reset() before a new run; closed_loop does)"
        )
    return out
