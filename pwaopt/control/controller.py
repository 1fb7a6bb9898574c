"""Switched one-step-ahead control of a PWARX model: Methods I-V of thesis section 4.3.

:class:`OneStepAhead` is stepped once per sample, as python-control's MPC
objects are: ``u = ctrl.step(y_history, u_history, r_next)`` returns u(t)
from the measured outputs up to y(t), the applied inputs up to u(t-1) and
the reference r(t+1); ``ctrl.reset()`` forgets the past (warm starts,
previous mode).  Details of the last step are in ``ctrl.last_step``
(:class:`StepInfo`).

The chicken-and-egg problem (section 4.3): with Classifier I the active mode
sigma(t) = h(x(t)) depends on the u(t) being computed.  The methods:

=======  =================================================================
method   how sigma(t) is chosen
=======  =================================================================
``I``    the classifier at the previous regressor x(t-1) (4.3.1)
``II``   law (4.10) for every mode, keep the least cost (4.11) (4.3.2)
``III``  law (4.10) for modes 0, 1, ...; keep the first whose u(t) makes the
         classifier pick that mode (4.3.3)
``IV``   for every mode s solve (4.12): minimise (4.11) subject to the
         classifier picking s, ``score_s - score_j >= margin`` for all
         j != s; keep the cheapest feasible (4.3.4)
``V``    Classifier II: the mode is h(x~(t)), known before u(t) (4.3.5)
=======  =================================================================

Method IV's solvers (``solver=``), one problem per mode searched in the
order of a lower bound on its cost (the cost of the unconstrained
minimiser) and skipped once that bound cannot beat the best feasible cost
found (branch and bound; exact, since the bound is valid):

* ``"exact"`` (one input): the global optimum.  The set {u : classifier
  picks s} within the admissible range is a union of intervals: in closed
  form for linear scores; for MLP/RBF scores the roots of the score margin
  along u are bracketed on a grid of ``n_grid`` points and refined by Brent's
  method (:mod:`pwaopt.solvers.exact1d`); the scalar quadratic is then
  minimised over those intervals in closed form.
* ``"ipopt"``: one CasADi ``nlpsol`` per mode built once, with the regressor
  history and reference as parameters, warm-started from the previous
  step's solution of that mode; ``stats()["success"]`` is checked and up to
  ``n_starts`` starts are tried while the solver fails or ends on the
  (non-convex) classifier constraint.
* ``"qp"`` (linear classifier, any number of inputs): the polyhedral region
  makes (4.12) a QP, solved by :func:`pwaopt.solvers.solve_qp` (OSQP).

Method IV searches u(t) within ``search_range`` (default: ``u_bounds`` if
given, else the classifier's training mean of u(t) plus or minus
:data:`SEARCH_WIDTH` standard deviations, where the classifier is not
extrapolating), intersected with the bounds and the rate limit.

When Methods III or IV find no admissible mode, the ``fallback`` rule picks
one and the law (4.10) for it is applied; the step is flagged
(``last_step.feasible`` is False) and never returns NaN:

* ``"V-rule"`` (default): the mode the classifier picks at x(t) with u(t)
  replaced by u(t-1), i.e. decided, as in Method V, from what is known
  before u(t);
* ``"least-cost"``: Method II's choice;
* ``"previous"``: Method I's choice;
* ``"max-margin"``: the mode whose own law (4.10) comes closest to being
  consistent, i.e. the largest ``score_s - max_{j != s} score_j`` of the
  classifier at x(t) with u(t) = u_s(t) (all of them are negative when no
  mode is consistent).  Method III's check asks whether this margin is
  positive; this rule takes the mode that fails it least.

The thesis (end of 4.3.3) only says that Method III "might need to resort to
one of the earlier two methods" (``"previous"`` or ``"least-cost"``).  When
several modes are consistent, Method III keeps the first in mode order, as
the thesis's procedure (modes 1, 2, ... in turn) does.

Input bounds ``u_bounds`` and rate limits ``|u(t) - u(t-1)| <= rate_limit``
are respected by every method (clipping of (4.10), exact for one input).
"""

from __future__ import annotations

import logging
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt._validation import check_choice, check_int, check_real
from pwaopt.control._scores import FastScores, margins
from pwaopt.control.laws import admissible_box, split_theta
from pwaopt.exceptions import DataError, InfeasibleProblemError, NotFittedError, SolverError
from pwaopt.solvers import exact1d

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_N_GRID",
    "DEFAULT_N_STARTS",
    "FALLBACKS",
    "METHODS",
    "SEARCH_WIDTH",
    "SOLVERS",
    "OneStepAhead",
    "StepInfo",
]

logger = logging.getLogger(__name__)

METHODS: tuple[str, ...] = ("I", "II", "III", "IV", "V")
SOLVERS: tuple[str, ...] = ("exact", "ipopt", "qp")
FALLBACKS: tuple[str, ...] = ("V-rule", "least-cost", "previous", "max-margin")
#: Default margin of the Method IV constraint score_s - score_j >= margin.
DEFAULT_MARGIN: float = 1e-3
#: Default number of grid points of the exact solver (nonlinear classifiers).
DEFAULT_N_GRID: int = 257
#: Default number of IPOPT starts per mode.
DEFAULT_N_STARTS: int = 3
#: Half-width, in training standard deviations of u(t), of the default search range.
SEARCH_WIDTH: float = 4.0
#: Modes whose lower bound is within this of the best cost found are not
#: searched (branch and bound); costs are squared output errors.
COST_TOL: float = 1e-9
#: Constraint violation accepted from IPOPT and OSQP solutions.
FEAS_TOL: float = 1e-7


@dataclass(frozen=True)
class StepInfo:
    """What one :meth:`OneStepAhead.step` did.

    Attributes
    ----------
    u : ndarray of shape (n_u,)
        The input returned.
    mode : int
        Model mode whose law produced u (from 0).
    feasible : bool
        False when Method III/IV found no admissible mode and the fallback
        rule was used (always True for Methods I, II, V).
    cost : float
        Cost (4.11) of u for that mode.
    n_solves : int
        Number of NLP/QP solves (Method IV with ``ipopt``/``qp``), else 0.
    solver_failures : int
        Solves that did not succeed (infeasible or not converged).
    """

    u: np.ndarray
    mode: int
    feasible: bool
    cost: float
    n_solves: int = 0
    solver_failures: int = 0


def _check_model(model: Any) -> tuple[np.ndarray, Any, int, int, str, int]:
    """Read (theta, classifier, na, nb, regressor, n_u) from a fitted PWARX model."""
    needed = ("na", "nb", "regressor")
    if not all(hasattr(model, k) for k in needed) or isinstance(model, (np.ndarray, dict)):
        raise TypeError(
            "model must be a fitted pwaopt.PWARX (with na, nb, regressor, theta_, classifier_), "
            f"got {type(model).__name__}"
        )
    try:
        theta = model.theta_
        classifier = model.classifier_
    except AttributeError:
        raise NotFittedError(
            f"this {type(model).__name__} is not fitted yet: call fit (or PWARX.from_parts) first"
        ) from None
    na = check_int(model.na, "model.na", minimum=0)
    nb = check_int(model.nb, "model.nb", minimum=0)
    regressor = str(model.regressor)
    if regressor not in ("standard", "modified"):
        raise ValueError(f"model.regressor must be 'standard' or 'modified', got {regressor!r}")
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    if not np.all(np.isfinite(theta)):
        raise DataError("model.theta_ holds NaN or infinite values")
    if nb < 1:
        raise ValueError(f"the model has no u(t) term (nb={nb}): it cannot be controlled")
    n_u = getattr(model, "n_u_", None)
    if n_u is None:
        n_u, rem = divmod(theta.shape[1] - 1 - na, nb)
        if rem or n_u < 1:
            raise ValueError(f"cannot infer the number of inputs from theta_ of shape {theta.shape}")
    n_u = check_int(n_u, "model.n_u_", minimum=1)
    if not hasattr(classifier, "scores") or not hasattr(classifier, "n_classes_"):
        raise TypeError(
            "model.classifier_ must be a fitted pwaopt.classifiers classifier, "
            f"got {type(classifier).__name__}"
        )
    n_feat = na + (nb if regressor == "standard" else nb - 1) * n_u
    if int(classifier.n_features_in_) != n_feat:
        raise ValueError(
            f"model.classifier_ takes {classifier.n_features_in_} features, but a {regressor!r} "
            f"regressor with na={na}, nb={nb}, n_u={n_u} has {n_feat}"
        )
    if int(classifier.n_classes_) != theta.shape[0]:
        raise ValueError(
            f"model.classifier_ has {classifier.n_classes_} modes but theta_ has {theta.shape[0]} rows"
        )
    return theta, classifier, na, nb, regressor, n_u


def _as_box(value: Any, n_u: int, name: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (lower, upper), got {value!r}") from None
    lo = np.broadcast_to(np.asarray(lo, dtype=float), (n_u,)).copy()
    hi = np.broadcast_to(np.asarray(hi, dtype=float), (n_u,)).copy()
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise DataError(f"{name} holds NaN")
    if np.any(lo > hi):
        raise ValueError(f"{name}: lower must be <= upper, got {lo} and {hi}")
    return lo, hi


class OneStepAhead:
    """Switched (weighted) one-step-ahead controller (4.9)/(4.10) of a PWARX model.

    Parameters
    ----------
    model : pwaopt.PWARX
        A fitted PWARX model (``theta_``, ``classifier_``, ``na``, ``nb``,
        ``regressor``, ``n_u_``).  Methods I-IV need ``regressor="standard"``
        (Classifier I; Method I also accepts "modified"); Method V needs
        ``regressor="modified"`` (Classifier II).  The laws (4.7)-(4.10)
        use the affine submodels; a model's ``output_limits`` play no part
        (inside the limits the saturated and the affine predictions agree, and
        no input moves a saturated prediction).
    method : {"I", "II", "III", "IV", "V"}, default "IV"
        How the active mode is chosen (module docstring, section 4.3).
    solver : {"exact", "ipopt", "qp"}, default "exact"
        Method IV's solver (ignored by the other methods).  ``exact`` needs
        one input; ``qp`` a linear classifier.
    lam : float, default 0.0
        Input weight lambda >= 0 of (4.10)/(4.11); 0 gives (4.9).
    margin : float, default 1e-3
        Method IV constraint ``score_s - score_j >= margin``.
    u_bounds : (lower, upper), optional
        Input bounds (scalars or arrays of length n_u; infinite allowed).
    rate_limit : float or array_like, optional
        Maximum ``|u(t) - u(t-1)|`` (positive).
    n_starts : int, default 3
        Maximum IPOPT starts per mode.
    fallback : {"V-rule", "least-cost", "previous", "max-margin"}, default "V-rule"
        Rule when Methods III/IV find no admissible mode (module docstring).
    search_range : (lower, upper), optional
        Range of u(t) searched by Method IV (see the module docstring).
    n_grid : int, default 257
        Grid points of the ``exact`` solver with a nonlinear classifier.
    ipopt_options : dict, optional
        Extra ``nlpsol`` options for IPOPT.
    prune : bool, default True
        Method IV: skip modes whose lower bound (the cost of their
        unconstrained minimiser) cannot beat the best feasible cost found
        (branch and bound; the result is the same up to :data:`COST_TOL`).
        False solves (4.12) for every mode, as the thesis describes.

    Attributes
    ----------
    history_length : int
        Number of past outputs (and inputs) :meth:`step` reads at most.
    last_step : StepInfo or None
        Details of the last step.

    Raises
    ------
    TypeError
        If ``model`` is not a PWARX-like fitted model.
    NotFittedError
        If ``model`` is not fitted.
    ValueError
        On an unknown method, solver or fallback, a method that does not
        fit the model's classifier (e.g. Method V with Classifier I), or bad
        numbers.

    Examples
    --------
    >>> ctrl = OneStepAhead(model, method="IV", solver="exact", lam=0.0)
    >>> u = ctrl.step(y[: t + 1], u[:t], r[t + 1])
    """

    def __init__(
        self,
        model: Any,
        method: str = "IV",
        solver: str = "exact",
        lam: float = 0.0,
        *,
        margin: float = DEFAULT_MARGIN,
        u_bounds: Any = None,
        rate_limit: Any = None,
        n_starts: int = DEFAULT_N_STARTS,
        fallback: str = "V-rule",
        search_range: Any = None,
        n_grid: int = DEFAULT_N_GRID,
        ipopt_options: dict[str, Any] | None = None,
        prune: bool = True,
    ) -> None:
        theta, classifier, na, nb, regressor, n_u = _check_model(model)
        self.method = check_choice(method, "method", METHODS)
        self.solver = check_choice(solver, "solver", SOLVERS)
        self.fallback = check_choice(fallback, "fallback", FALLBACKS)
        self.lam = check_real(lam, "lam", minimum=0.0)
        self.margin = check_real(margin, "margin", minimum=0.0)
        self.n_starts = check_int(n_starts, "n_starts", minimum=1)
        self.n_grid = check_int(n_grid, "n_grid", minimum=3)
        if not isinstance(prune, bool):
            raise TypeError(f"prune must be True or False, got {type(prune).__name__}")
        self.prune = prune
        if self.method == "V" and regressor != "modified":
            raise ValueError(
                "Method V needs a Classifier II model (regressor='modified', the classifier "
                "on x~(t) without u(t)); this model has regressor='standard': use Methods I-IV"
            )
        if self.method in ("II", "III", "IV") and regressor != "standard":
            raise ValueError(
                f"Method {self.method} resolves the causality issue of Classifier I and needs "
                "regressor='standard'; with a Classifier II model use Method V"
            )
        if self.method == "IV" and self.solver == "exact" and n_u != 1:
            raise ValueError(f"solver='exact' needs a single input, the model has n_u={n_u}: use 'qp' or 'ipopt'")
        if self.method == "IV" and self.solver == "qp" and not getattr(classifier, "is_linear", False):
            raise ValueError(
                f"solver='qp' needs polyhedral regions (a linear classifier); the model's "
                f"classifier is {getattr(classifier, 'kind', type(classifier).__name__)!r}: "
                "use 'exact' or 'ipopt'"
            )
        self.model = model
        self.na, self.nb, self.n_u, self.regressor = na, nb, n_u, regressor
        self.n_modes = int(theta.shape[0])
        self._theta = theta.copy()
        self._law = split_theta(theta, na, nb, n_u)
        self._B = self._law.B
        self._R = self._law.R[:, :-1].copy()
        self._c = self._law.R[:, -1].copy()
        self._den = np.sum(self._B**2, axis=1) + self.lam
        # law (4.10) as u = gain_s * e_s; a zero denominator gives u = 0 (minimum norm)
        self._gain = np.where(
            self._den[:, None] > 0.0, self._B / np.where(self._den > 0.0, self._den, 1.0)[:, None], 0.0
        )
        self._gain1 = self._gain[:, 0].copy()
        self._b1 = self._B[:, 0].copy()
        self._arange = np.arange(theta.shape[0])
        self._fast = FastScores(classifier)
        self._n_x = na + nb * n_u
        if u_bounds is None:
            self._u_lo = np.full(n_u, -np.inf)
            self._u_hi = np.full(n_u, np.inf)
        else:
            self._u_lo, self._u_hi = _as_box(u_bounds, n_u, "u_bounds")
        self.u_bounds = None if u_bounds is None else (self._u_lo.copy(), self._u_hi.copy())
        if rate_limit is None:
            self._rate = None
        else:
            rate = np.broadcast_to(np.asarray(rate_limit, dtype=float), (n_u,)).copy()
            if not np.all(rate > 0) or np.any(np.isnan(rate)):
                raise ValueError(f"rate_limit must be positive, got {rate_limit!r}")
            self._rate = rate
        self.rate_limit = None if self._rate is None else self._rate.copy()
        self._search = self._search_range(search_range, classifier)
        if self.method == "IV" and not (np.all(np.isfinite(self._search[0])) and np.all(np.isfinite(self._search[1]))):
            raise ValueError(
                f"Method IV needs a finite search range of u(t), got {self._search}: give "
                "search_range or finite u_bounds"
            )
        self._others = [np.delete(np.arange(self.n_modes), s) for s in range(self.n_modes)]
        self._nlps: list[Any] | None = None
        if self.method == "IV" and self.solver == "ipopt":
            self._nlps = self._build_nlps(classifier, ipopt_options)
        self.history_length = max(na + 1, nb)
        self.reset()

    # ------------------------------------------------------------ set-up
    def _search_range(self, search_range: Any, classifier: Any) -> tuple[np.ndarray, np.ndarray]:
        if search_range is not None:
            lo, hi = _as_box(search_range, self.n_u, "search_range")
        elif self.u_bounds is not None and np.all(np.isfinite(self._u_lo)) and np.all(np.isfinite(self._u_hi)):
            lo, hi = self._u_lo.copy(), self._u_hi.copy()
        elif self.regressor == "standard":
            sl = slice(self.na, self.na + self.n_u)
            mean = np.asarray(classifier.mean_, dtype=float)[sl]
            scale = np.asarray(classifier.scale_, dtype=float)[sl]
            lo, hi = mean - SEARCH_WIDTH * scale, mean + SEARCH_WIDTH * scale
            lo = np.where(np.isfinite(self._u_lo), np.maximum(lo, self._u_lo), lo)
            hi = np.where(np.isfinite(self._u_hi), np.minimum(hi, self._u_hi), hi)
        else:
            lo, hi = self._u_lo.copy(), self._u_hi.copy()
        return lo, hi

    def _build_nlps(self, classifier: Any, options: dict[str, Any] | None) -> list[Any]:
        import casadi as ca

        from pwaopt.solvers.nlp import ParametricNLP

        na, nb, n_u = self.na, self.nb, self.n_u
        n_mod = na + (nb - 1) * n_u
        nlps = []
        for s in range(self.n_modes):
            u = ca.SX.sym("u", n_u)
            p = ca.SX.sym("p", n_mod + 1)
            x = ca.vertcat(p[:na], u, p[na:n_mod])
            r = p[n_mod]
            yhat = ca.dot(ca.DM(self._theta[s, :-1]), x) + float(self._theta[s, -1])
            f = (yhat - r) ** 2 + self.lam * ca.sumsqr(u)
            if self.n_modes > 1:
                sc = classifier.to_casadi(x)
                g = ca.vertcat(*[sc[s] - sc[j] for j in self._others[s]])
            else:
                g = ca.SX(0, 1)
            # no relaxation of the classifier constraint: a solution must make the classifier pick s
            opts = {"ipopt.bound_relax_factor": 0.0, **(options or {})}
            nlps.append(ParametricNLP(u, p, f, g, name=f"method_iv_mode{s}", options=opts))
        return nlps

    def reset(self) -> None:
        """Forget the past: previous mode (Method I) and warm starts (IPOPT)."""
        self._prev_mode: int | None = None
        self._warm: dict[int, np.ndarray] = {}
        self.last_step: StepInfo | None = None

    def __repr__(self) -> str:
        extra = f", solver={self.solver!r}" if self.method == "IV" else ""
        return (
            f"OneStepAhead(method={self.method!r}{extra}, lam={self.lam}, "
            f"n_modes={self.n_modes}, na={self.na}, nb={self.nb})"
        )

    # ------------------------------------------------------------ stepping
    def _parse(self, y_history: Any, u_history: Any) -> tuple[np.ndarray, np.ndarray]:
        y = np.asarray(y_history, dtype=float)
        if y.ndim == 2 and y.shape[1] == 1:
            y = y[:, 0]
        if y.ndim != 1:
            raise DataError(f"y_history must be 1-D (time along axis 0), got shape {np.shape(y_history)}")
        if y.shape[0] < self.na:
            raise DataError(
                f"y_history needs at least na={self.na} outputs (..., y(t-1), y(t)), got {y.shape[0]}"
            )
        u = np.asarray(u_history, dtype=float)
        if u.ndim == 1 and (self.n_u == 1 or u.shape[0] == 0):
            u = u.reshape(-1, 1) if self.n_u == 1 else u.reshape(0, self.n_u)
        if u.ndim != 2 or u.shape[1] != self.n_u:
            want = "(k,) or (k, 1)" if self.n_u == 1 else f"(k, {self.n_u})"
            raise DataError(f"u_history must have shape {want}, got {np.shape(u_history)}")
        if u.shape[0] < self.nb - 1:
            raise DataError(
                f"u_history needs at least nb-1={self.nb - 1} inputs (..., u(t-1)), got {u.shape[0]}"
            )
        return y, u

    def step(self, y_history: Any, u_history: Any, r_next: Any) -> Any:
        """Compute u(t).

        Parameters
        ----------
        y_history : array_like of shape (k,)
            Measured outputs ``..., y(t-1), y(t)`` (most recent last), at least
            ``na`` of them (Method I reads ``na + 1``).
        u_history : array_like of shape (k,) or (k, n_u)
            Applied inputs ``..., u(t-2), u(t-1)``, at least ``nb - 1``.
        r_next : float
            Reference r(t+1), the desired y(t+1).

        Returns
        -------
        float or ndarray of shape (n_u,)
            u(t): a float for a single-input model.

        Raises
        ------
        DataError
            On NaN/inf, wrong shapes or too short histories.
        """
        y, u = self._parse(y_history, u_history)
        if isinstance(r_next, numbers.Real):
            r = float(r_next)
        else:
            r_arr = np.asarray(r_next, dtype=float)
            if r_arr.size != 1:
                raise DataError(f"r_next must be a scalar, got shape {r_arr.shape}")
            r = float(r_arr.reshape(()))
        na, nb = self.na, self.nb
        y_lags = y[: -na - 1 : -1] if na else y[:0]
        u_lags = u[-1 : -nb : -1].reshape(-1)
        x_mod = np.concatenate((y_lags, u_lags))
        if not (np.isfinite(r) and np.isfinite(x_mod).all()):
            raise DataError(
                "y_history, u_history and r_next must be finite where used; got NaN or inf "
                f"(r_next={r})"
            )
        u_prev = u[-1] if u.shape[0] else None
        info = self._solve(x_mod, r, u_prev, y, u)
        self.last_step = info
        self._prev_mode = info.mode
        return float(info.u[0]) if self.n_u == 1 else info.u.copy()

    # ------------------------------------------------------------ methods
    def _box(self, u_prev: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        if self._rate is None:
            return self._u_lo, self._u_hi
        return admissible_box(u_prev, self._u_lo, self._u_hi, self._rate)

    def _laws(self, e: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Law (4.10) for every mode, clipped: inputs (N, n_u) and costs (4.11) (N,)."""
        U = np.minimum(np.maximum(self._gain * e[:, None], lo), hi)
        res = np.sum(self._B * U, axis=1) - e
        return U, res * res + self.lam * np.sum(U * U, axis=1)

    def _full_x(self, x_mod: np.ndarray, U: np.ndarray) -> np.ndarray:
        na, n_u = self.na, self.n_u
        X = np.empty((U.shape[0], self._n_x))
        X[:, :na] = x_mod[:na]
        X[:, na : na + n_u] = U
        X[:, na + n_u :] = x_mod[na:]
        return X

    def _previous_mode(self, y: np.ndarray, u: np.ndarray) -> int:
        """Method I: the classifier at x(t-1) (or x~(t-1)); else the mode used last."""
        na, nb = self.na, self.nb
        if y.shape[0] >= na + 1 and u.shape[0] >= nb:
            y_prev = y[-2 : -na - 2 : -1] if na else y[:0]
            start = 1 if self.regressor == "modified" else 0
            u_prev = u[::-1][start:nb].reshape(-1)
            return self._fast.predict1(np.concatenate((y_prev, u_prev)))
        return 0 if self._prev_mode is None else self._prev_mode

    def _fallback_mode(
        self, x_mod: np.ndarray, U: np.ndarray, J: np.ndarray, y: np.ndarray, u: np.ndarray
    ) -> int:
        """The fallback rule's mode, given every mode's (clipped) law ``U`` and cost ``J``."""
        if self.fallback == "least-cost":
            return int(np.argmin(J))
        if self.fallback == "previous":
            return self._previous_mode(y, u)
        if self.fallback == "max-margin":
            return int(np.argmax(self._own_margin(self._fast.scores(self._full_x(x_mod, U)))))
        u_hold = u[-1] if u.shape[0] else np.zeros(self.n_u)
        return self._fast.predict1(self._full_x(x_mod, u_hold[None, :])[0])

    def _solve(
        self, x_mod: np.ndarray, r: float, u_prev: np.ndarray | None, y: np.ndarray, u: np.ndarray
    ) -> StepInfo:
        e = r - (self._R @ x_mod + self._c)
        lo, hi = self._box(u_prev)
        method = self.method
        if method == "V":
            s = self._fast.predict1(x_mod)
            return self._law_info(s, e, lo, hi, True)
        if method == "I":
            return self._law_info(self._previous_mode(y, u), e, lo, hi, True)
        if method == "IV":
            return self._method_iv(x_mod, e, lo, hi, y, u)
        U, J = self._laws(e, lo, hi)
        if method == "II":
            s = int(np.argmin(J))
            return StepInfo(U[s].copy(), s, True, float(J[s]))
        if method == "III":
            picked = np.argmax(self._fast.scores(self._full_x(x_mod, U)), axis=1)
            ok = np.flatnonzero(picked == np.arange(self.n_modes))
            if ok.size:
                s = int(ok[0])
                return StepInfo(U[s].copy(), s, True, float(J[s]))
            s = self._fallback_mode(x_mod, U, J, y, u)
            return StepInfo(U[s].copy(), s, False, float(J[s]))
        raise ValueError(f"unknown method {method!r}")  # pragma: no cover - checked in __init__

    def _law_info(self, s: int, e: np.ndarray, lo: np.ndarray, hi: np.ndarray, feasible: bool) -> StepInfo:
        es = float(e[s])
        if self.n_u == 1:
            v = self._gain1[s] * es
            lo0, hi0 = float(lo[0]), float(hi[0])
            v = lo0 if v < lo0 else (hi0 if v > hi0 else v)
            res = float(self._b1[s]) * v - es
            return StepInfo(np.array([v]), s, feasible, res * res + self.lam * v * v)
        us = np.minimum(np.maximum(self._gain[s] * es, lo), hi)
        res = float(self._B[s] @ us) - es
        return StepInfo(us, s, feasible, res * res + self.lam * float(us @ us))

    # ------------------------------------------------------------ Method IV
    def _method_iv(
        self,
        x_mod: np.ndarray,
        e: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        y: np.ndarray,
        u: np.ndarray,
    ) -> StepInfo:
        slo, shi = self._search
        if self.solver == "exact":  # one input: plain floats
            lo0, hi0, slo0, shi0 = float(lo[0]), float(hi[0]), float(slo[0]), float(shi[0])
            L0 = lo0 if lo0 > slo0 else slo0
            H0 = hi0 if hi0 < shi0 else shi0
            if L0 > H0:  # search range and admissible box disjoint: keep the admissible edge
                L0 = H0 = lo0 if lo0 > shi0 else hi0
            best = self._iv_exact(x_mod, e, L0, H0)
            n_solves = failures = 0
        else:
            L = np.maximum(lo, slo)
            H = np.minimum(hi, shi)
            bad = L > H
            if np.any(bad):  # search range and admissible box disjoint: keep the admissible edge
                L = np.where(bad, np.where(lo > shi, lo, hi), L)
                H = np.where(bad, L, H)
            best, n_solves, failures = self._iv_solve(x_mod, e, L, H)
        if best is None:
            U, J = self._laws(e, lo, hi)
            s = self._fallback_mode(x_mod, U, J, y, u)
            return StepInfo(U[s].copy(), s, False, float(J[s]), n_solves, failures)
        s, us, cost = best
        return StepInfo(np.asarray(us, dtype=float).reshape(self.n_u), s, True, cost, n_solves, failures)

    def _iv_exact(self, x_mod: np.ndarray, e: np.ndarray, L: float, H: float) -> tuple[int, np.ndarray, float] | None:
        b = self._b1
        q2 = self._den
        q1 = -2.0 * b * e
        q0 = e * e
        x0 = self._full_x(x_mod, np.zeros((1, 1)))[0]
        line = self._fast.line(x0, self.na)
        vert = self._gain1 * e  # the minimiser of (4.11), law (4.10)
        N = self.n_modes
        if self._fast.kind == "linear":
            su = line._su
            s0 = line._s0
            A = su[:, None] - su[None, :]
            C = s0[:, None] - s0[None, :] - self.margin
            Ls, Hs, ok = exact1d.linear_feasible_intervals(A, C, L, H, ~np.eye(N, dtype=bool))
            us = np.minimum(np.maximum(vert, Ls), Hs)
            cost = np.where(ok, (q2 * us + q1) * us + q0, np.inf)
            s = int(np.argmin(cost))
            if not np.isfinite(cost[s]):
                return None
            return s, np.array([us[s]]), float(cost[s])
        v = np.minimum(np.maximum(vert, L), H)
        res_v = b * v - e
        lb = res_v * res_v + self.lam * v * v
        feas = self._own_margin(line.at(v)) >= 0.0
        best: tuple[int, np.ndarray, float] | None = None
        incumbent = np.inf
        cand = np.where(feas, lb, np.inf)
        s = int(np.argmin(cand))
        if feas[s]:
            best, incumbent = (s, np.array([v[s]]), float(lb[s])), float(lb[s])
            if self.prune and np.min(lb) >= incumbent - COST_TOL:
                return best
        grid = values = None
        for s in np.argsort(lb, kind="stable"):
            s = int(s)
            if self.prune and lb[s] >= incumbent - COST_TOL:
                break
            if feas[s]:
                continue
            if grid is None:
                grid = np.linspace(L, H, self.n_grid)
                values = margins(line.at(grid), self.margin)
            others = self._others[s]
            margin = self.margin

            def f(uu: float, s: int = s, others: np.ndarray = others) -> float:
                sc = line.at1(uu)
                return float(sc[s] - sc[others].max() - margin)

            res = exact1d.minimize_quadratic_superlevel(
                float(q2[s]), float(q1[s]), float(q0[s]), f, grid, values[:, s],
                upper=incumbent if self.prune else np.inf,
            )
            if res is not None and res[1] < incumbent:
                best, incumbent = (s, np.array([res[0]]), float(res[1])), float(res[1])
        return best

    def _own_margin(self, S: np.ndarray) -> np.ndarray:
        """``S[s, s] - max_{j != s} S[s, j] - margin`` for scores ``S`` (N, N) at mode s's point."""
        if self.n_modes == 1:
            return np.full(1, np.inf)
        ar = self._arange
        own = S[ar, ar]
        S2 = S.copy()
        S2[ar, ar] = -np.inf
        return own - S2.max(axis=1) - self.margin

    def _lower_bounds(self, e: np.ndarray, L: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Starting points (clipped law) and valid lower bounds of every mode's cost."""
        den = self._den
        Uc = np.minimum(np.maximum(self._gain * e[:, None], L), H)
        if self.n_u == 1:  # the clipped vertex minimises the convex cost on the interval
            res = self._b1 * Uc[:, 0] - e
            lb = res * res + self.lam * Uc[:, 0] ** 2
        else:  # unconstrained minimum lam e^2 / (b^T b + lam)
            lb = np.where(den > 0.0, self.lam * e * e / np.where(den > 0.0, den, 1.0), e * e)
        return Uc, lb

    def _cost(self, s: int, e: np.ndarray, us: np.ndarray) -> float:
        res = float(self._B[s] @ us) - e[s]
        return res * res + self.lam * float(us @ us)

    def _feasible(self, x_mod: np.ndarray, s: int, us: np.ndarray, tol: float) -> bool:
        sc = self._fast.scores1(self._full_x(x_mod, us[None, :])[0])
        if self.n_modes == 1:
            return True
        return bool(float(sc[s] - sc[self._others[s]].max() - self.margin) >= -tol)

    def _iv_solve(
        self, x_mod: np.ndarray, e: np.ndarray, L: np.ndarray, H: np.ndarray
    ) -> tuple[tuple[int, np.ndarray, float] | None, int, int]:
        Uc, lb = self._lower_bounds(e, L, H)
        # modes whose clipped law is already picked by the classifier first (ties of lb)
        picked = np.argmax(self._fast.scores(self._full_x(x_mod, Uc)), axis=1) == np.arange(self.n_modes)
        order = np.lexsort((~picked, np.floor(lb / COST_TOL)))
        best: tuple[int, np.ndarray, float] | None = None
        incumbent = np.inf
        n_solves = failures = 0
        for s in order:
            s = int(s)
            if self.prune and lb[s] >= incumbent - COST_TOL:
                break
            if self.solver == "ipopt":
                res, k, fails = self._solve_ipopt(s, x_mod, e, L, H, Uc[s])
            else:
                res, k, fails = self._solve_qp(s, x_mod, e, L, H)
            n_solves += k
            failures += fails
            if res is not None and res[1] < incumbent:
                best, incumbent = (s, res[0], res[1]), res[1]
        return best, n_solves, failures

    def _starts(self, s: int, L: np.ndarray, H: np.ndarray, u_law: np.ndarray) -> list[np.ndarray]:
        starts = []
        warm = self._warm.get(s)
        if warm is not None:
            starts.append(np.minimum(np.maximum(warm, L), H))
        starts.append(u_law)
        extra = self.n_starts - len(starts)
        if extra > 0:
            fr = (np.arange(extra) + 0.5) / extra
            starts.extend(L + f * (H - L) for f in fr)
        out: list[np.ndarray] = []
        for st in starts:
            st = np.where(np.isfinite(st), st, 0.0)
            if not any(np.allclose(st, o, rtol=0, atol=1e-9) for o in out):
                out.append(st)
        return out[: self.n_starts]

    def _solve_ipopt(
        self, s: int, x_mod: np.ndarray, e: np.ndarray, L: np.ndarray, H: np.ndarray, u_law: np.ndarray
    ) -> tuple[tuple[np.ndarray, float] | None, int, int]:
        if self._nlps is None:  # pragma: no cover - built in __init__ for this solver
            raise SolverError("the IPOPT problems were not built")
        nlp = self._nlps[s]
        # parameters: x~(t) and r(t+1) (= e_s plus the free response of mode s)
        r = float(e[s]) + float(self._R[s] @ x_mod + self._c[s])
        p = np.concatenate((x_mod, [r]))
        best: tuple[np.ndarray, float] | None = None
        k = fails = 0
        starts = self._starts(s, L, H, u_law)
        if self._fast.kind == "linear":  # convex constraint set: one start suffices
            starts = starts[:1]
        for x0 in starts:
            res = nlp.solve(x0, p, lbx=L, ubx=H, lbg=self.margin, ubg=np.inf)
            k += 1
            us = np.minimum(np.maximum(res.x, L), H)
            if not (res.success and np.all(np.isfinite(us)) and self._feasible(x_mod, s, us, FEAS_TOL)):
                fails += 1
                continue
            cost = self._cost(s, e, us)
            if best is None or cost < best[1]:
                best = (us, cost)
            if res.g.size == 0 or float(np.min(res.g)) - self.margin > 1e-6:
                break  # constraint inactive: minimum of the convex cost over the box, global for s
        if best is not None:
            self._warm[s] = best[0].copy()
        return best, k, fails

    def _solve_qp(
        self, s: int, x_mod: np.ndarray, e: np.ndarray, L: np.ndarray, H: np.ndarray
    ) -> tuple[tuple[np.ndarray, float] | None, int, int]:
        from pwaopt.solvers import LinearConstraints, solve_qp

        b = self._B[s]
        n_u = self.n_u
        P = 2.0 * (np.outer(b, b) + self.lam * np.eye(n_u)) + 1e-12 * np.eye(n_u)
        q = -2.0 * b * e[s]
        G = h = None
        if self.n_modes > 1:
            x0 = self._full_x(x_mod, np.zeros((1, n_u)))[0]
            W = self._fast._W  # (n_x, N): scores = x @ W + b
            s0 = x0 @ W + self._fast._b
            Wu = W[self.na : self.na + n_u].T  # (N, n_u)
            others = self._others[s]
            G = -(Wu[s][None, :] - Wu[others])
            h = s0[s] - s0[others] - self.margin
        cons = LinearConstraints(
            lb=np.where(np.isfinite(L), L, -1e20), ub=np.where(np.isfinite(H), H, 1e20), G=G, h=h
        )
        try:
            x = solve_qp(P, q, cons)
        except InfeasibleProblemError:
            return None, 1, 1
        except SolverError as exc:
            logger.debug("QP of mode %d failed: %s", s, exc)
            return None, 1, 1
        us = np.minimum(np.maximum(x, L), H)
        if not self._feasible(x_mod, s, us, FEAS_TOL):
            return None, 1, 1
        return (us, self._cost(s, e, us)), 1, 0
