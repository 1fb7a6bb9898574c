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

Method IV's solvers (``solver=``: ``"exact"``, ``"ipopt"``, ``"qp"``) are the
searches of :mod:`pwaopt.control.method_iv`, each built once per controller;
all visit the modes in the order of a lower bound on their cost and skip
those that cannot beat the best feasible cost found (branch and bound).

Method IV searches u(t) within ``search_range`` (default: ``u_bounds`` if
given, else the classifier's training mean of u(t) plus or minus
:data:`SEARCH_WIDTH` standard deviations, where the classifier is not
extrapolating), intersected with the bounds and the rate limit.  A classifier
given as affine scores ``(W, b)`` to ``PWARX.from_parts`` has no training
statistics (mean 0, scale 1), so Method IV then needs ``search_range`` or
finite ``u_bounds``.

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
from pwaopt.control.checks import as_box, check_histories, check_model, check_rate
from pwaopt.control.laws import admissible_box
from pwaopt.control.method_iv import (
    COST_TOL,
    FEAS_TOL,
    SEARCHES,
    ExactSearch,
    IpoptSearch,
    QPSearch,
)
from pwaopt.control.switched_law import SwitchedLaw
from pwaopt.exceptions import DataError

__all__ = [
    "COST_TOL",
    "DEFAULT_MARGIN",
    "DEFAULT_N_GRID",
    "FEAS_TOL",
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
SOLVERS: tuple[str, ...] = tuple(SEARCHES)
FALLBACKS: tuple[str, ...] = ("V-rule", "least-cost", "previous", "max-margin")
#: Default margin of the Method IV constraint score_s - score_j >= margin.
DEFAULT_MARGIN: float = 1e-3
#: Default number of grid points of the exact solver (nonlinear classifiers).
DEFAULT_N_GRID: int = 257
#: Default number of IPOPT starts per mode.
DEFAULT_N_STARTS: int = 3
#: Half-width, in training standard deviations of u(t), of the default search range.
SEARCH_WIDTH: float = 4.0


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
        theta, classifier, na, nb, regressor, n_u = check_model(model)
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
        self._law = SwitchedLaw(theta, na, nb, n_u, self.lam, classifier, self.margin)
        if u_bounds is None:
            self._u_lo = np.full(n_u, -np.inf)
            self._u_hi = np.full(n_u, np.inf)
        else:
            self._u_lo, self._u_hi = as_box(u_bounds, n_u, "u_bounds")
        self.u_bounds = None if u_bounds is None else (self._u_lo.copy(), self._u_hi.copy())
        self._rate = check_rate(rate_limit, n_u)
        self.rate_limit = None if self._rate is None else self._rate.copy()
        search = self._search_range(search_range, classifier)
        if self.method == "IV" and not (np.all(np.isfinite(search[0])) and np.all(np.isfinite(search[1]))):
            raise ValueError(
                f"Method IV needs a finite search range of u(t), got {search}: give "
                "search_range or finite u_bounds"
            )
        #: Method IV's search (:mod:`pwaopt.control.method_iv`), built once; None for Methods I-III, V
        self.search = None
        if self.method == "IV":
            if self.solver == "exact":
                self.search = ExactSearch(self._law, search, prune, self.n_grid)
            elif self.solver == "ipopt":
                self.search = IpoptSearch(self._law, search, prune, classifier, self.n_starts, ipopt_options)
            else:
                self.search = QPSearch(self._law, search, prune)
        self.history_length = max(na + 1, nb)
        self.reset()

    # ------------------------------------------------------------ set-up
    def _search_range(self, search_range: Any, classifier: Any) -> tuple[np.ndarray, np.ndarray]:
        if search_range is not None:
            lo, hi = as_box(search_range, self.n_u, "search_range")
        elif self.u_bounds is not None and np.all(np.isfinite(self._u_lo)) and np.all(np.isfinite(self._u_hi)):
            lo, hi = self._u_lo.copy(), self._u_hi.copy()
        elif self.regressor == "standard":
            sl = slice(self.na, self.na + self.n_u)
            mean = np.asarray(classifier.mean_, dtype=float)[sl]
            scale = np.asarray(classifier.scale_, dtype=float)[sl]
            if self.method == "IV" and not np.any(mean) and np.all(scale == 1.0):
                raise ValueError(
                    "Method IV needs a search range of u(t): this model's classifier has no training statistics "
                    "(affine (W, b) scores of PWARX.from_parts) to centre the default range on; give "
                    "search_range or finite u_bounds")
            lo, hi = mean - SEARCH_WIDTH * scale, mean + SEARCH_WIDTH * scale
            lo = np.where(np.isfinite(self._u_lo), np.maximum(lo, self._u_lo), lo)
            hi = np.where(np.isfinite(self._u_hi), np.minimum(hi, self._u_hi), hi)
        else:
            lo, hi = self._u_lo.copy(), self._u_hi.copy()
        return lo, hi

    def reset(self) -> None:
        """Forget the past: previous mode (Method I) and warm starts (IPOPT)."""
        self._prev_mode: int | None = None
        if self.search is not None:
            self.search.reset()
        self.last_step: StepInfo | None = None

    def __repr__(self) -> str:
        extra = f", solver={self.solver!r}" if self.method == "IV" else ""
        return (
            f"OneStepAhead(method={self.method!r}{extra}, lam={self.lam}, "
            f"n_modes={self.n_modes}, na={self.na}, nb={self.nb})"
        )

    # ------------------------------------------------------------ stepping
    def _parse(self, y_history: Any, u_history: Any) -> tuple[np.ndarray, np.ndarray]:
        return check_histories(y_history, u_history, self.na, self.nb, self.n_u)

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
            On wrong shapes or too short histories, or NaN/inf in ``r_next``,
            the last ``na + 1`` outputs or the last ``max(nb, 1)`` inputs given
            (x(t), the x(t-1) of Method I, and u(t-1) of the rate limit and
            the fallback).
        """
        y, u = self._parse(y_history, u_history)
        if isinstance(r_next, (bool, np.bool_)):
            raise DataError(f"r_next must be a number, got {r_next!r}")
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
        # what any method, rate limit or fallback may read: x(t) and x(t-1) (Method I), u(t-1)
        read = np.concatenate((y[-na - 1 :], u[-max(nb, 1) :].reshape(-1)))
        if not (np.isfinite(r) and np.isfinite(read).all()):
            raise DataError(
                f"r_next, the last {na + 1} outputs of y_history and the last {max(nb, 1)} inputs of u_history "
                f"must be finite; got NaN or inf (r_next={r})"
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

    def _previous_mode(self, y: np.ndarray, u: np.ndarray) -> int:
        """Method I: the classifier at x(t-1) (or x~(t-1)); else the mode used last."""
        na, nb = self.na, self.nb
        if y.shape[0] >= na + 1 and u.shape[0] >= nb:
            y_prev = y[-2 : -na - 2 : -1] if na else y[:0]
            start = 1 if self.regressor == "modified" else 0
            u_prev = u[::-1][start:nb].reshape(-1)
            return self._law.fast.predict1(np.concatenate((y_prev, u_prev)))
        return 0 if self._prev_mode is None else self._prev_mode

    def _fallback_mode(
        self, x_mod: np.ndarray, U: np.ndarray, J: np.ndarray, y: np.ndarray, u: np.ndarray
    ) -> int:
        """The fallback rule's mode, given every mode's (clipped) law ``U`` and cost ``J``."""
        law = self._law
        if self.fallback == "least-cost":
            return int(np.argmin(J))
        if self.fallback == "previous":
            return self._previous_mode(y, u)
        if self.fallback == "max-margin":
            return int(np.argmax(law.own_margin(law.fast.scores(law.full_x(x_mod, U)))))
        u_hold = u[-1] if u.shape[0] else np.zeros(self.n_u)
        return law.fast.predict1(law.full_x(x_mod, u_hold[None, :])[0])

    def _solve(
        self, x_mod: np.ndarray, r: float, u_prev: np.ndarray | None, y: np.ndarray, u: np.ndarray
    ) -> StepInfo:
        law = self._law
        e = law.error(x_mod, r)
        lo, hi = self._box(u_prev)
        method = self.method
        if method == "V":
            return self._law_info(law.fast.predict1(x_mod), e, lo, hi)
        if method == "I":
            return self._law_info(self._previous_mode(y, u), e, lo, hi)
        if method == "IV":
            best, n_solves, failures = self.search.solve(x_mod, e, lo, hi)
            if best is not None:
                s, us, cost = best
                return StepInfo(np.asarray(us, dtype=float).reshape(self.n_u), s, True, cost, n_solves, failures)
            U, J = law.laws(e, lo, hi)
            s = self._fallback_mode(x_mod, U, J, y, u)
            return StepInfo(U[s].copy(), s, False, float(J[s]), n_solves, failures)
        U, J = law.laws(e, lo, hi)
        if method == "II":
            s = int(np.argmin(J))
            return StepInfo(U[s].copy(), s, True, float(J[s]))
        if method == "III":
            ok = np.flatnonzero(law.picks(x_mod, U))
            if ok.size:
                s = int(ok[0])
                return StepInfo(U[s].copy(), s, True, float(J[s]))
            s = self._fallback_mode(x_mod, U, J, y, u)
            return StepInfo(U[s].copy(), s, False, float(J[s]))
        raise ValueError(f"unknown method {method!r}")  # pragma: no cover - checked in __init__

    def _law_info(self, s: int, e: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> StepInfo:
        us, cost = self._law.law(s, e, lo, hi)
        return StepInfo(us, s, True, cost)
