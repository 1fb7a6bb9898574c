"""Model predictive control over an identified PWARX model: horizons beyond Method IV's one step.

:class:`PredictiveControl` is stepped like :class:`pwaopt.control.OneStepAhead`
(``u = ctrl.step(y_history, u_history, r_next)``, ``ctrl.reset()``,
``ctrl.last_step``), so it runs in :func:`pwaopt.control.closed_loop`.  At time t
it solves, for the horizon H,

.. math::

    \\min_{u(t..t+H-1)} \\sum_{k=1}^{H} q\\, \\ell(\\hat y(t+k) - r(t+k))
        + \\sum_{k=0}^{H-1} \\lambda\\, \\ell(u(t+k)) + \\rho\\, \\ell(u(t+k) - u(t+k-1))

subject to the PWARX model (4.1)/(4.7) with its switching (4.8),
``u_lo <= u <= u_hi``, ``|u(t+k) - u(t+k-1)| <= rate_limit`` and
``y_lo <= y <= y_hi``, and applies the first input (receding horizon).
``l(e) = e^2`` (``cost="quadratic"``) or ``|e|`` (``cost="1-norm"``).  With
H = 1, q = 1, rho = 0 and the quadratic cost the problem is Method IV's
(4.11)-(4.12); the ``"enumerate"``, ``"miqp"`` (and, for the 1-norm,
``"milp"``) answers then equal Method IV's (tested).

Solvers (``solver=``):

===============  ==================================================================
``"milp"``       exact: big-M MLD model over the polyhedral regions, 1-norm cost,
                 HiGHS (default) or CBC (``mi_solver``); reports the MIP gap
``"miqp"``       exact: the same model, quadratic cost, Bonmin (B-BB, zero gaps)
``"enumerate"``  exact: branch and bound over mode sequences, one QP per node
                 (DAQP); quadratic cost
``"ipopt"``      local: the smooth (softmax-gated) model, or the hard model with
``"fatrop"``     the classifier as a constraint (``gating="hard"``), as a
``"sqp"``        multiple-shooting NLP; IPOPT, FATROP or CasADi's sqpmethod
                 with qrqp
===============  ==================================================================

See :mod:`pwaopt.control.mixed_integer`, :mod:`pwaopt.control.enumeration` and
:mod:`pwaopt.control.shooting`
for the formulations.  The exact solvers need a classifier with polyhedral
regions (``classifier.regions()``, e.g. ``"logistic"``, ``"linear-svm"``) and
finite input bounds (the big-M constants and the enumeration's pruning come
from them).

Reference preview: ``step`` takes r(t+1) (held over the horizon) or an array
``r(t+1..t+H)``; a controller built with ``preview=reference`` reads the
future reference from it, counting the steps since :meth:`reset` (as
:func:`~pwaopt.control.closed_loop` steps it), and checks that the r(t+1)
it is given matches.

Warm start: the previous plan shifted by one step (its last input repeated),
and for the enumeration its mode sequence, which is explored first.

Failures (solver failure, infeasible problem, time-out without an incumbent,
an answer outside the bounds) never return NaN: the ``fallback`` input is
applied and ``last_step.feasible`` is False, ``last_step.fallback`` names it:

* ``"method-iv"`` (default): Method IV (Method V for a Classifier II model) of
  :class:`~pwaopt.control.OneStepAhead` with the same bounds, rate limit,
  ``lam`` and margin;
* ``"shifted"``: the previous plan's next input, clipped into the admissible
  box (Method IV when there is no previous plan);
* ``"hold"``: u(t-1), clipped into the admissible box.

A time-out with a feasible incumbent (``"enumerate"``, HiGHS) applies the
incumbent: ``feasible`` stays True, ``optimal`` is False and ``gap`` > 0.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt._validation import as_array, check_choice, check_int, check_real
from pwaopt.limits import MAX_HORIZON, MAX_MEMORY
from pwaopt.control._horizon import (
    HardModel,
    Solution,
    StepData,
    check_horizon,
    check_preview,
    check_y_bounds,
    horizon_reference,
    objective,
)
from pwaopt.control.checks import as_box, check_histories, check_rate
from pwaopt.control.controller import DEFAULT_MARGIN, OneStepAhead
from pwaopt.control.laws import admissible_box
from pwaopt.exceptions import DataError
from pwaopt.solvers.plugins import check_plugin

__all__ = ["COSTS", "PREDICTIVE_FALLBACKS", "PREDICTIVE_SOLVERS", "PredictiveControl", "PredictiveStep"]

logger = logging.getLogger(__name__)

PREDICTIVE_SOLVERS: tuple[str, ...] = ("milp", "miqp", "enumerate", "ipopt", "fatrop", "sqp")
COSTS: tuple[str, ...] = ("quadratic", "1-norm")
PREDICTIVE_FALLBACKS: tuple[str, ...] = ("method-iv", "shifted", "hold")
GATINGS: tuple[str, ...] = ("smooth", "hard")
DISTURBANCES: tuple[str, ...] = ("none", "constant")
_EXACT = ("milp", "miqp", "enumerate")
_NLP = ("ipopt", "fatrop", "sqp")
#: Constraint violation accepted from a solver's input before it is rejected.
BOUND_TOL: float = 1e-6


@dataclass(frozen=True)
class PredictiveStep:
    """What one :meth:`PredictiveControl.step` did.

    Attributes
    ----------
    u : ndarray of shape (n_u,)
        The input applied, u(t).
    mode : int
        Mode sigma(t) of the plan (the classifier's, from 0; for the smooth
        model the largest gate weight).
    feasible : bool
        False when the fallback was applied.
    cost : float
        Objective of the applied plan (for a fallback: of the fallback input
        followed by its hold, on the hard model).
    plan_u : ndarray of shape (H, n_u)
        The planned inputs u(t..t+H-1).
    plan_y : ndarray of shape (H,)
        The model's predictions y(t+1..t+H) along the plan.
    plan_modes : ndarray of int, shape (H,)
        Modes along the plan.
    success : bool
        The solver reported success.
    optimal : bool
        Proven globally optimal (exact solvers that finished with gap 0).
    gap : float
        Relative optimality gap reported or proven (0 for a finished exact
        solve, ``inf`` when unknown: local NLP solvers and failures).
    status : str
        The solver's status.
    solve_seconds : float
        Wall-clock time of the solve.
    n_solves : int
        QPs (enumeration), branch-and-bound nodes (MILP) or iterations (NLP).
    fallback : str or None
        The fallback rule used, if any.
    """

    u: np.ndarray
    mode: int
    feasible: bool
    cost: float
    plan_u: np.ndarray
    plan_y: np.ndarray
    plan_modes: np.ndarray
    success: bool
    optimal: bool
    gap: float
    status: str
    solve_seconds: float
    n_solves: int = 0
    fallback: str | None = None


def _check_output_limits(model: Any, y_bounds: tuple[float, float] | None) -> None:
    """Refuse a model whose ``output_limits`` a plan could reach: the plans use the affine submodels.

    Inside the limits the saturated and the affine predictions agree, so
    ``y_bounds`` within the limits make every feasible plan the model's own.
    """
    lo, hi = getattr(model, "limits", (-np.inf, np.inf))
    if lo == -np.inf and hi == np.inf:
        return
    ylo, yhi = (-np.inf, np.inf) if y_bounds is None else y_bounds
    if ylo < lo or yhi > hi:
        raise ValueError(
            f"the model saturates its output (output_limits={model.output_limits}), which the predictive "
            "controller does not model (its plans use the affine submodels, whose later predictions would "
            f"differ from the model's); give y_bounds within the limits ({lo:g}, {hi:g}), where the two agree"
        )


class PredictiveControl:
    """Receding-horizon control of a PWARX model (module docstring).

    Parameters
    ----------
    model : pwaopt.PWARX or pwaopt.pwarx.SmoothPWARX
        Fitted model.  The exact solvers use the hard model (a smooth
        model's ``to_pwarx()``); the NLP solvers the smooth model (a hard
        model's ``SmoothPWARX.from_pwarx(model, temperature)``) unless
        ``gating="hard"``.
    horizon : int, default 5
        H >= 1.
    solver : {"milp", "miqp", "enumerate", "ipopt", "fatrop", "sqp"}, default "enumerate"
    cost : {"quadratic", "1-norm"}, optional
        Default: "1-norm" for ``"milp"``, "quadratic" otherwise (the only
        ones those solvers take).
    q, lam, rho : float, default 1, 0, 0
        Weights of the tracking error, the input (lambda of (4.11)) and the
        input increment.
    u_bounds : (lower, upper), optional
        Input bounds (scalars or length n_u); finite for the exact solvers.
    rate_limit : float or array_like, optional
        Maximum ``|u(t+k) - u(t+k-1)|`` (positive).
    y_bounds : (lower, upper), optional
        Output bounds on the predictions (hard constraints).
    margin : float, default 1e-3
        Classifier margin (as :class:`OneStepAhead`).
    preview : array_like of shape (T,), optional
        The reference ``r`` of the run (``r[t]`` is the desired y(t)), for
        preview (module docstring).
    fallback : {"method-iv", "shifted", "hold"}, default "method-iv"
    time_limit : float, optional
        Seconds per solve (HiGHS, CBC, Bonmin, IPOPT and the enumeration
        honour it; FATROP and sqpmethod stop at ``max_iter``).
    mi_solver : str, optional
        ``"highs"`` (default) or ``"cbc"`` for ``"milp"``; ``"bonmin"`` for ``"miqp"``.
    qp_solver : str, default "daqp"
        CasADi conic plugin of the enumeration's QPs.
    gating : {"smooth", "hard"}, default "smooth"
        NLP solvers: the softmax-gated model, or the hard model with the
        mode sequence of the warm start fixed and the classifier's
        ``score_s - score_j >= margin`` as constraints.
    temperature : float, default 1.0
        Softmax temperature of the smooth model built from a hard one.
    max_iter : int, optional
        Iteration limit of the NLP solvers.
    solver_options : dict, optional
        Extra options of the CasADi solver object.
    disturbance : {"none", "constant"}, default "none"
        ``"constant"``: offset-free prediction, ``y(t+k+1) = theta^T phi(t+k) + d(t)``
        with ``d(t)`` the model's last one-step error ``y(t) - yhat(t|t-1)``
        (filtered by ``disturbance_gain``), held over the horizon.
    disturbance_gain : float, default 1.0
        ``a`` in ``d(t) = (1 - a) d(t-1) + a (y(t) - yhat(t|t-1))``, ``0 < a <= 1``.
    max_horizon : int, default :data:`pwaopt.limits.MAX_HORIZON`
        Largest ``horizon`` accepted (a SizeLimitError names it): the
        problems grow with H.
    max_memory : float, default :data:`pwaopt.limits.MAX_MEMORY`
        Limit (bytes) of ``solver="enumerate"``'s memory estimate (its dense
        QPs grow with H^3; :func:`pwaopt.control.enumeration.levels_memory`).

    Raises
    ------
    TypeError
        If ``model`` is not a fitted PWARX, or an exact solver is asked for
        a model whose classifier has no polyhedral regions (the message
        names what to use).
    ValueError
        On unknown choices, a cost the solver does not take, infinite input
        bounds for an exact solver, lower > upper bounds, non-positive rate
        limits.
        Also: ``y_bounds`` that no output meets; a model with
        ``output_limits`` for the exact solvers or hard gating (their plans
        use the affine submodels) unless ``y_bounds`` lie inside the limits;
        a fallback other than ``"hold"`` whose Method IV cannot be built.
    SizeLimitError
        If ``horizon`` exceeds ``max_horizon``, or the enumeration's memory
        estimate ``max_memory``.
    """

    def __init__(
        self,
        model: Any,
        horizon: int = 5,
        solver: str = "enumerate",
        *,
        cost: str | None = None,
        q: float = 1.0,
        lam: float = 0.0,
        rho: float = 0.0,
        u_bounds: Any = None,
        rate_limit: Any = None,
        y_bounds: Any = None,
        margin: float = DEFAULT_MARGIN,
        preview: Any = None,
        fallback: str = "method-iv",
        time_limit: float | None = None,
        mi_solver: str | None = None,
        qp_solver: str = "daqp",
        gating: str = "smooth",
        temperature: float = 1.0,
        max_iter: int | None = None,
        solver_options: dict[str, Any] | None = None,
        disturbance: str = "none",
        disturbance_gain: float = 1.0,
        max_horizon: int = MAX_HORIZON,
        max_memory: float = MAX_MEMORY,
    ) -> None:
        from pwaopt.pwarx import SmoothPWARX

        self.solver = check_choice(solver, "solver", PREDICTIVE_SOLVERS)
        self.horizon = check_horizon(horizon, max_horizon)
        self.cost = self._check_cost(cost)
        self.q = check_real(q, "q", minimum=0.0)
        self.lam = check_real(lam, "lam", minimum=0.0)
        self.rho = check_real(rho, "rho", minimum=0.0)
        self.margin = check_real(margin, "margin", minimum=0.0)
        self.fallback = check_choice(fallback, "fallback", PREDICTIVE_FALLBACKS)
        self.gating = check_choice(gating, "gating", GATINGS)
        self.disturbance = check_choice(disturbance, "disturbance", DISTURBANCES)
        self.disturbance_gain = check_real(disturbance_gain, "disturbance_gain", minimum=0.0)
        if not 0.0 < self.disturbance_gain <= 1.0:
            raise ValueError(f"disturbance_gain must be in (0, 1], got {disturbance_gain!r}")
        self.time_limit = None if time_limit is None else check_real(time_limit, "time_limit", minimum=0.0, strict=True)
        self.max_iter = None if max_iter is None else check_int(max_iter, "max_iter", minimum=1)
        self.smooth_model = model if isinstance(model, SmoothPWARX) else None
        hard = model.to_pwarx() if isinstance(model, SmoothPWARX) else model
        self.hm = HardModel(hard)
        self.model = model
        n_u = self.hm.n_u
        self.n_u, self.na, self.nb = n_u, self.hm.na, self.hm.nb
        if u_bounds is None:
            self._u_lo, self._u_hi = np.full(n_u, -np.inf), np.full(n_u, np.inf)
        else:
            self._u_lo, self._u_hi = as_box(u_bounds, n_u, "u_bounds")
        self.u_bounds = None if u_bounds is None else (self._u_lo.copy(), self._u_hi.copy())
        self._rate = check_rate(rate_limit, n_u)
        self.rate_limit = None if self._rate is None else self._rate.copy()
        self.y_bounds = check_y_bounds(y_bounds)
        if self.solver in _EXACT or self.gating == "hard":  # the smooth NLP's graph saturates as the model does
            _check_output_limits(hard, self.y_bounds)
        self._preview = None if preview is None else check_preview(preview)
        if self.solver in _EXACT and not (np.all(np.isfinite(self._u_lo)) and np.all(np.isfinite(self._u_hi))):
            raise ValueError(
                f"solver={self.solver!r} needs finite u_bounds: the big-M constants and the pruning bounds "
                f"are derived from them, got u_bounds={u_bounds!r}"
            )
        opts = dict(solver_options or {})
        if mi_solver is not None and self.solver not in ("milp", "miqp"):
            raise ValueError(f"mi_solver is for solver='milp' or 'miqp', not solver={self.solver!r}")
        if self.solver in ("milp", "miqp"):
            from pwaopt.control.mixed_integer import MI_SOLVERS, MixedIntegerBackend

            mi = mi_solver or MI_SOLVERS[self.solver][0]
            if mi not in MI_SOLVERS[self.solver]:
                raise ValueError(
                    f"mi_solver for solver={self.solver!r} must be one of {MI_SOLVERS[self.solver]}, got {mi!r}"
                )
            check_plugin("nlpsol" if mi == "bonmin" else "conic", mi)
            self.mi_solver = mi
            self._backend: Any = MixedIntegerBackend(
                self.hm, self.horizon, self.solver, mi, q=self.q, lam=self.lam, rho=self.rho, rate=self._rate,
                y_bounds=self.y_bounds, margin=self.margin, time_limit=self.time_limit, options=opts)
        elif self.solver == "enumerate":
            from pwaopt.control.enumeration import EnumerateBackend

            check_plugin("conic", qp_solver)
            self.mi_solver = None
            self._backend = EnumerateBackend(
                self.hm, self.horizon, q=self.q, lam=self.lam, rho=self.rho, rate=self._rate,
                y_bounds=self.y_bounds, margin=self.margin, time_limit=self.time_limit, qp_solver=qp_solver,
                max_memory=check_real(max_memory, "max_memory", minimum=0.0, strict=True))
        else:
            from pwaopt.control.shooting import PWARXShooting

            self.mi_solver = None
            smooth = self.smooth_model
            if smooth is None and self.gating == "smooth":
                smooth = SmoothPWARX.from_pwarx(hard, temperature=temperature)
            self.smooth_model = smooth
            self._backend = PWARXShooting(
                self.hm, smooth, self.horizon, self.solver, gating=self.gating, q=self.q, lam=self.lam,
                rho=self.rho, u_bounds=(self._u_lo, self._u_hi), rate=self._rate, y_bounds=self.y_bounds,
                margin=self.margin, time_limit=self.time_limit, max_iter=self.max_iter, options=opts)
        self._fallback_ctrl = None if self.fallback == "hold" else self._build_fallback(hard)
        #: Whether the solver's model is the smooth one (NLP solvers, smooth gating), else the hard model.
        self._smooth_predictions = self.smooth_model is not None and self.solver in _NLP and self.gating == "smooth"
        self._smooth_fn = self.smooth_model.to_casadi() if self._smooth_predictions else None
        self.history_length = max(self.na + 1, self.nb, 2)
        self.reset()

    # ------------------------------------------------------------ set-up
    def _check_cost(self, cost: str | None) -> str:
        if cost is None:
            return "1-norm" if self.solver == "milp" else "quadratic"
        cost = check_choice(cost, "cost", COSTS)
        if self.solver == "milp" and cost != "1-norm":
            raise ValueError("solver='milp' minimises the 1-norm cost; for the quadratic cost use 'miqp' or 'enumerate'")
        if self.solver != "milp" and cost != "quadratic":
            raise ValueError(f"solver={self.solver!r} minimises the quadratic cost; for the 1-norm cost use 'milp'")
        return cost

    def _build_fallback(self, hard: Any) -> OneStepAhead:
        """The one-step controller of the fallbacks other than ``"hold"``."""
        method = "V" if self.hm.regressor == "modified" else "IV"
        if self.n_u == 1:
            osolver = "exact"
        elif getattr(self.hm.classifier, "is_linear", False):
            osolver = "qp"
        else:
            osolver = "ipopt"
        try:
            return OneStepAhead(hard, method=method, solver=osolver, lam=self.lam, margin=self.margin,
                                u_bounds=self.u_bounds, rate_limit=self.rate_limit)
        except ValueError as exc:
            raise ValueError(f"fallback={self.fallback!r} steps with Method {method} when a plan fails, which cannot "
                             f"be built here ({exc}); give finite u_bounds, or fallback='hold'") from None

    def reset(self) -> None:
        """Forget the past: warm starts, the step counter of the preview, the last step."""
        self._plan: np.ndarray | None = None
        self._plan_pieces: np.ndarray | None = None
        self._t = 0
        self._d = 0.0
        self.last_step: PredictiveStep | None = None
        if self._fallback_ctrl is not None:
            self._fallback_ctrl.reset()
        if hasattr(self._backend, "reset"):
            self._backend.reset()

    def __repr__(self) -> str:
        return (f"PredictiveControl(horizon={self.horizon}, solver={self.solver!r}, cost={self.cost!r}, "
                f"n_modes={self.hm.n_modes}, na={self.na}, nb={self.nb})")

    # ------------------------------------------------------------ stepping
    def _parse(self, y_history: Any, u_history: Any) -> tuple[np.ndarray, np.ndarray]:
        return check_histories(y_history, u_history, max(self.na, 1), self.nb, self.n_u)

    def _reference(self, r_next: Any) -> np.ndarray:
        return horizon_reference(r_next, self.horizon, self._t, self._preview)

    def step(self, y_history: Any, u_history: Any, r_next: Any) -> Any:
        """Compute u(t).

        Parameters
        ----------
        y_history : array_like of shape (k,)
            Measured outputs ``..., y(t)``, at least ``na``.
        u_history : array_like of shape (k,) or (k, n_u)
            Applied inputs ``..., u(t-1)``, at least ``nb - 1``.
        r_next : float or array_like
            r(t+1), or the preview ``r(t+1), r(t+2), ...`` (padded with its
            last value to H entries).

        Returns
        -------
        float or ndarray of shape (n_u,)
            u(t) (a float for one input).

        Raises
        ------
        DataError
            On NaN/inf, wrong shapes, too short histories, a preview out of step.
        """
        y, u = self._parse(y_history, u_history)
        ref = self._reference(r_next)
        na, nb = self.na, self.nb
        y_lags = y[::-1][:na].copy()
        u_lags = u[::-1][: nb - 1].copy() if nb > 1 else np.zeros((0, self.n_u))
        if not (np.all(np.isfinite(y_lags)) and np.all(np.isfinite(u_lags))):
            raise DataError("y_history and u_history must be finite where used; got NaN or inf")
        u_prev = u[-1].copy() if u.shape[0] else None
        if u_prev is not None and not np.all(np.isfinite(u_prev)):
            raise DataError("u_history[-1] must be finite")
        if self.disturbance == "constant":
            self._d = self._estimate_disturbance(y, u)
        data = StepData(y_lags=y_lags, u_lags=u_lags, u_prev=u_prev, ref=ref, d=self._d)
        info = self._solve(data, y, u)
        self.last_step = info
        self._t += 1
        return float(info.u[0]) if self.n_u == 1 else info.u.copy()

    def _estimate_disturbance(self, y: np.ndarray, u: np.ndarray) -> float:
        """``d(t) = (1 - a) d(t-1) + a (y(t) - yhat(t|t-1))``: the model's last one-step error, filtered."""
        na, nb, n_u = self.na, self.nb, self.n_u
        if y.shape[0] < na + 1 or u.shape[0] < nb:
            return self._d
        x = np.concatenate((y[::-1][1: na + 1], u[::-1][:nb].reshape(-1)))
        if not np.all(np.isfinite(x)):  # d would stay NaN for every later step
            raise DataError(f"the disturbance estimate reads y(t-1..t-{na}) and u(t-1..t-{nb}): y_history and "
                            "u_history must be finite there; got NaN or inf")
        if self._smooth_fn is not None:
            pred = float(self._smooth_fn(x)[0])
        else:
            hm = self.hm
            s = hm.fast.predict1(x[hm.classifier_index])
            pred = float(hm.theta[s, :-1] @ x + hm.theta[s, -1])
        del n_u
        a = self.disturbance_gain
        return (1.0 - a) * self._d + a * (float(y[-1]) - pred)

    def _warm(self) -> np.ndarray | None:
        if self._plan is None:
            return None
        return np.vstack((self._plan[1:], self._plan[-1:]))

    def _solve(self, data: StepData, y: np.ndarray, u: np.ndarray) -> PredictiveStep:
        H = self.horizon
        ulo, uhi = self.hm.reachable_inputs(data, self._u_lo, self._u_hi, self._rate, H)
        warm = self._warm()
        start = time.perf_counter()
        if np.any(ulo > uhi):
            sol = Solution(np.zeros((H, self.n_u)), np.inf, False, False, np.inf,
                           "infeasible: u(t-1) is farther outside the input bounds than the rate limit allows")
        elif self.solver == "enumerate":
            wp = None if self._plan_pieces is None else np.concatenate((self._plan_pieces[1:], self._plan_pieces[-1:]))
            sol = self._backend.solve(data, ulo, uhi, wp)
        else:
            sol = self._backend.solve(data, ulo, uhi, warm)
        seconds = time.perf_counter() - start
        ok = sol.success and np.all(np.isfinite(sol.u_plan)) and np.isfinite(sol.cost)
        if ok:
            ok = bool(np.all(sol.u_plan >= ulo - BOUND_TOL) and np.all(sol.u_plan <= uhi + BOUND_TOL))
            if not ok:
                sol.status += " (input outside the admissible box)"
        if ok and self.y_bounds is not None and not self._smooth_predictions:
            yp, _ = self.hm.simulate(data, sol.u_plan)
            tol = BOUND_TOL * (1.0 + np.max(np.abs(yp)))
            if np.any(yp < self.y_bounds[0] - tol) or np.any(yp > self.y_bounds[1] + tol):
                ok = False
                sol.status += " (prediction outside y_bounds)"
        if ok:
            plan = np.clip(sol.u_plan, ulo, uhi)
            plan_y, plan_modes = self._predict(data, plan)
            cost, optimal, gap = float(sol.cost), bool(sol.optimal), float(sol.gap)
            if (sol.modes is not None and not self._smooth_predictions
                    and not np.array_equal(np.asarray(sol.modes, dtype=int), plan_modes)):
                # a plan on a region boundary (possible with margin=0): the solver assumed a mode the classifier
                # does not give there, so its cost is not the model's; the model's own cost is reported
                sol.status += " (the solver's modes are not the classifier's on a region boundary)"
                cost, optimal, gap = self.objective(data, plan), False, np.inf
            self._plan = plan
            self._plan_pieces = getattr(sol, "pieces", None)
            return PredictiveStep(plan[0].copy(), int(plan_modes[0]), True, cost, plan, plan_y,
                                  plan_modes, bool(sol.success), optimal, gap, sol.status,
                                  seconds, int(sol.n_solves), None)
        logger.debug("predictive step failed (%s): fallback %s", sol.status, self.fallback)
        u0 = self._fallback_input(data, y, u)
        plan = np.tile(u0, (H, 1))
        plan_y, plan_modes = self._predict(data, plan)
        self._plan = None
        self._plan_pieces = None
        return PredictiveStep(u0, int(plan_modes[0]), False, self.objective(data, plan), plan, plan_y, plan_modes,
                              bool(sol.success), False, np.inf, sol.status, seconds, int(sol.n_solves),
                              self.fallback)

    def _predict(self, data: StepData, plan: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._smooth_predictions:
            return self._backend.predict(data, plan)
        return self.hm.simulate(data, plan)

    def _fallback_input(self, data: StepData, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        lo, hi = admissible_box(data.u_prev, self._u_lo, self._u_hi, self._rate)
        if self.fallback == "shifted" and self._plan is not None:  # a one-step plan repeats its last input
            return np.clip(self._plan[min(1, self._plan.shape[0] - 1)], lo, hi)
        if self.fallback == "hold" and data.u_prev is not None:
            return np.clip(data.u_prev, lo, hi)
        if self.fallback == "hold":
            return np.clip(np.zeros(self.n_u), lo, hi)
        assert self._fallback_ctrl is not None  # built for every fallback but "hold", handled above
        self._fallback_ctrl.step(y, u[:, 0] if self.n_u == 1 else u, float(data.ref[0]))
        return np.clip(np.asarray(self._fallback_ctrl.last_step.u, dtype=float).reshape(self.n_u), lo, hi)

    def objective(self, data: StepData, plan: np.ndarray) -> float:
        """The objective of a plan on the model the solver uses (hard model for the exact solvers)."""
        yp, _ = self._predict(data, plan)
        return objective(self.cost, self.q, self.lam, self.rho, yp, data.ref, plan, data.u_prev)

    def plan_cost(self, y_history: Any, u_history: Any, plan: Any, reference: Any) -> float:
        """The objective of an input plan (H, n_u) from the given histories, on the hard model.

        Lets one compare the plans of different solvers on the same problem.
        """
        y, u = self._parse(y_history, u_history)
        ref = as_array(reference, "reference", ndim=(0, 1)).reshape(-1)
        if ref.size < 1:
            raise DataError("reference needs at least 1 value, got 0")
        if ref.size < self.horizon:
            ref = np.concatenate((ref, np.full(self.horizon - ref.size, ref[-1])))
        pl = as_array(plan, "plan", ndim=(1, 2))
        if pl.size != self.horizon * self.n_u:
            raise DataError(f"plan must hold H x n_u = {self.horizon} x {self.n_u} inputs, got shape {pl.shape}")
        pl = pl.reshape(self.horizon, self.n_u)
        data = StepData(y[::-1][: self.na].copy(),
                        u[::-1][: self.nb - 1].copy() if self.nb > 1 else np.zeros((0, self.n_u)),
                        u[-1].copy() if u.shape[0] else None, ref[: self.horizon], self._d)
        yp, _ = self.hm.simulate(data, pl)
        return objective(self.cost, self.q, self.lam, self.rho, yp, data.ref, pl, data.u_prev)
