"""Transition models of switched nonlinear systems (thesis section 5.4.2).

For the switched nonlinear system (5.51)-(5.52)

.. math::

    \\xi(t+1) = f_{\\sigma(t)}(\\xi(t), u(t)), \\qquad y(t) = h(\\xi(t)),

with the origin an equilibrium (``f_i(0, 0) = 0``, ``h(0) = 0``), this module gives

* the *local linear* transition models: the linearisation (5.53)-(5.57) at the
  origin, passed to :func:`pwaopt.transition.transition_models`
  (:func:`linearize_switched`, :func:`local_transition_models`);
* the *numerically exact* input-output maps (5.65),
  ``y(t+p) = F_sequence(y(t..t+p-1), u(t..t+p-1))``, valid in a neighbourhood of
  the origin under Assumption 5.2: the p-step observation map (5.59)-(5.60)
  ``H(xi, U) = Y`` is solved for the state with a CasADi rootfinder, started at
  the linear state estimate (5.37) of the linearised system, and the state is
  propagated with (5.64) (:func:`nonlinear_transition_models`).

Keys are switching sequences ``(sigma(t), ..., sigma(t+p-1))`` with modes
numbered from 0; the thesis writes the subscripts in the reverse order, so its
``F_{21}`` of (5.80) (``sigma(t) = 1``, ``sigma(t+1) = 2``) is the key ``(0, 1)``.

With ``r > 1`` outputs the observation map is ``R^p -> R^{p r}`` and
overdetermined; the state is then the root of the normal equations
``J^T (H(xi, U) - Y) = 0`` (the nonlinear counterpart of the Moore-Penrose
left inverse used for the linear models), which is exact on the system's outputs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
import itertools
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import as_array, check_choice, check_int, check_real
from pwaopt.exceptions import DataError, SolverError
from pwaopt.solvers import root_solver, solver_stats
from pwaopt.transition.linear import DEFAULT_TOL, transition_models
from pwaopt.transition.model import TransitionModel

__all__ = [
    "NonlinearTransitionModel",
    "linearize_switched",
    "local_transition_models",
    "nonlinear_transition_models",
    "simulate_switched_nonlinear",
]

MapLike = Callable[..., Any]  # a casadi.Function or a callable on casadi SX

#: Largest |f_i(0, 0)|, |h(0)| accepted as "the origin is an equilibrium".
_EQUILIBRIUM_TOL = 1e-12


# ---------------------------------------------------------------------------
# Symbolic evaluation of the user's maps
# ---------------------------------------------------------------------------


def _call(fun: MapLike, args: list, name: str, n_out: int | None) -> Any:
    """Evaluate ``fun`` on SX arguments; return an SX column (of n_out entries if given)."""
    if not callable(fun):
        raise TypeError(f"{name} must be a casadi.Function or a callable, got {type(fun).__name__}")
    try:
        out = fun(*args)
    except (TypeError, RuntimeError, NotImplementedError) as exc:
        raise TypeError(f"{name} could not be evaluated on casadi.SX symbols: {exc}") from None
    if isinstance(out, (list, tuple)):
        try:
            out = ca.vertcat(*[ca.SX(o) if not isinstance(o, ca.SX) else o for o in out])
        except (TypeError, NotImplementedError, RuntimeError):
            raise TypeError(
                f"{name} must return a casadi.SX expression or a list of them"
            ) from None
    elif isinstance(out, (int, float, np.ndarray, ca.DM)):
        out = ca.SX(ca.DM(out))
    if not isinstance(out, ca.SX):
        raise TypeError(
            f"{name} must return a casadi.SX expression when called on SX symbols, "
            f"got {type(out).__name__}"
        )
    if n_out is not None and out.numel() != n_out:
        raise DataError(f"{name} must return {n_out} value(s), got shape {out.shape}")
    return ca.reshape(out, out.numel(), 1)


@dataclass(frozen=True)
class _NLSystem:
    """The switched nonlinear system as SX functions."""

    f: list  # casadi.Function (xi, u) -> xi_next, one per mode
    h: Any  # casadi.Function xi -> y
    n_states: int
    n_inputs: int
    n_outputs: int

    @property
    def n_modes(self) -> int:
        return len(self.f)


def _parse(fs: Sequence[MapLike], h: MapLike, n_states: int, n_inputs: int) -> _NLSystem:
    n = check_int(n_states, "n_states", minimum=1)
    q = check_int(n_inputs, "n_inputs", minimum=1)
    if callable(fs) or isinstance(fs, (str, bytes)) or not isinstance(fs, Sequence):
        raise TypeError("fs must be a sequence of N state maps f_i(xi, u), one per subsystem")
    if len(fs) == 0:
        raise DataError("fs must hold at least one state map, got none")
    xi = ca.SX.sym("xi", n)
    u = ca.SX.sym("u", q)
    f_funs = []
    for i, f in enumerate(fs):
        if isinstance(f, ca.Function) and f.n_in() != 2:
            raise TypeError(f"fs[{i}] must be a casadi.Function with the two inputs (xi, u)")
        e = _call(f, [xi, u], f"fs[{i}]", n)
        f_funs.append(ca.Function(f"f{i}", [xi, u], [e], ["xi", "u"], ["xi_next"]))
    if isinstance(h, ca.Function) and h.n_in() != 1:
        raise TypeError("h must be a casadi.Function with the single input xi")
    he = _call(h, [xi], "h", None)
    r = int(he.numel())
    if r < 1:
        raise DataError("h must return at least one output")
    h_fun = ca.Function("h", [xi], [he], ["xi"], ["y"])
    # The origin must be an equilibrium under zero input (section 5.4.2).
    z, zu = np.zeros(n), np.zeros(q)
    for i, fi in enumerate(f_funs):
        v = np.array(fi(z, zu), dtype=float).ravel()
        if not np.all(np.isfinite(v)) or np.max(np.abs(v)) > _EQUILIBRIUM_TOL:
            raise DataError(
                f"fs[{i}](0, 0) = {v.tolist()}, but the origin must be an equilibrium "
                f"(f_i(0, 0) = 0, section 5.4.2)"
            )
    v = np.array(h_fun(z), dtype=float).ravel()
    if not np.all(np.isfinite(v)) or np.max(np.abs(v)) > _EQUILIBRIUM_TOL:
        raise DataError(f"h(0) = {v.tolist()}, but the output must vanish at the origin (h(0) = 0)")
    return _NLSystem(f_funs, h_fun, n, q, r)


# ---------------------------------------------------------------------------
# (a) Local linear transition models
# ---------------------------------------------------------------------------


def _linearize(sys: _NLSystem) -> tuple[list, list, np.ndarray]:
    xi = ca.SX.sym("xi", sys.n_states)
    u = ca.SX.sym("u", sys.n_inputs)
    z, zu = np.zeros(sys.n_states), np.zeros(sys.n_inputs)
    As, Bs = [], []
    for f in sys.f:
        e = f(xi, u)
        jac = ca.Function("lin_f", [xi, u], [ca.jacobian(e, xi), ca.jacobian(e, u)])
        A, B = jac(z, zu)
        As.append(np.array(A, dtype=float))  # (5.55)
        Bs.append(np.array(B, dtype=float))  # (5.56)
    C = np.array(ca.Function("lin_h", [xi], [ca.jacobian(sys.h(xi), xi)])(z), dtype=float)  # (5.57)
    return As, Bs, C


def linearize_switched(
    fs: Sequence[MapLike], h: MapLike, n_states: int, n_inputs: int = 1
) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Linearisation (5.53)-(5.57) of a switched nonlinear system at the origin.

    Parameters
    ----------
    fs : sequence of N maps
        State maps ``f_i(xi, u)`` of (5.51), modes numbered from 0: each a
        ``casadi.Function`` with inputs ``(xi, u)`` or a Python callable that
        accepts ``casadi.SX`` column vectors ``xi`` (n_states) and ``u``
        (n_inputs) and returns the next state.
    h : map
        Output map ``h(xi)`` of (5.52), common to all subsystems.
    n_states : int
        Order p of the subsystems.
    n_inputs : int, default 1
        Number q of inputs.

    Returns
    -------
    As : list of N arrays (p, p)
        ``df_i/dxi`` at (0, 0), (5.55).
    Bs : list of N arrays (p, q)
        ``df_i/du`` at (0, 0), (5.56).
    C : array (r, p)
        ``dh/dxi`` at 0, (5.57).

    Raises
    ------
    DataError
        If the origin is not an equilibrium (``f_i(0, 0) != 0`` or
        ``h(0) != 0``) or a map returns the wrong number of values.
    """
    return _linearize(_parse(fs, h, n_states, n_inputs))


def local_transition_models(
    fs: Sequence[MapLike],
    h: MapLike,
    n_states: int,
    n_inputs: int = 1,
    *,
    tol: float = DEFAULT_TOL,
) -> dict[tuple[int, ...], TransitionModel]:
    """Local linear transition models of a switched nonlinear system.

    The models (5.39) of the linearisation (5.53)-(5.57) at the origin; they
    are the first-order terms of the exact maps (5.65).

    Parameters
    ----------
    fs, h, n_states, n_inputs
        As for :func:`linearize_switched`.
    tol : float, default 1e-10
        Rank tolerance of Assumption 5.2, as in
        :func:`pwaopt.transition.transition_models`.

    Returns
    -------
    dict
        ``{(sigma(t), ..., sigma(t+p-1)): TransitionModel}``, ``N**p`` entries.

    Raises
    ------
    UnobservableError
        If the linearised system violates Assumption 5.2 for some sequence.
    """
    As, Bs, C = linearize_switched(fs, h, n_states, n_inputs)
    return transition_models(As, Bs, C, tol=tol)


# ---------------------------------------------------------------------------
# (b) Exact transition maps F_sequence (5.65)
# ---------------------------------------------------------------------------


def _window(value: Any, name: str, p: int, width: int) -> np.ndarray:
    arr = as_array(value, name, ndim=(1, 2))
    if arr.ndim == 1 and width == 1:
        arr = arr.reshape(-1, 1)
    if arr.shape != (p, width):
        alt = f" or ({p},)" if width == 1 else ""
        raise DataError(f"{name} must have shape ({p}, {width}){alt}, got {arr.shape}")
    return arr


@dataclass(frozen=True)
class NonlinearTransitionModel:
    """The input-output map (5.65) of one switching sequence, near the origin.

    Parameters
    ----------
    sequence : tuple of int
        ``(sigma(t), ..., sigma(t+p-1))``, modes numbered from 0.
    function : casadi.Function
        ``F(Y, U) -> y(t+p)`` with ``Y`` (p, r) the outputs ``y(t..t+p-1)`` and
        ``U`` (p, q) the inputs ``u(t..t+p-1)`` (rows are times). It embeds the
        rootfinder and can be called on ``casadi.MX`` (e.g. inside an NLP).
    state_function : casadi.Function
        ``Phi(Y, U) -> xi(t)``, the state of (5.63).
    rootfinder : casadi.Function
        Solves the observation equations (5.60) for xi: ``(xi_guess, [vec(Y); vec(U)]) -> xi``.
    guess : casadi.Function
        ``(Y, U) -> xi_guess``, the start of the rootfinder.
    output : casadi.Function
        ``(xi, U) -> y(t+p)``, the map (5.64).
    linear : TransitionModel
        The local linear transition model of the same sequence.
    """

    sequence: tuple[int, ...]
    function: Any
    state_function: Any = field(repr=False)
    rootfinder: Any = field(repr=False)
    guess: Any = field(repr=False)
    output: Any = field(repr=False)
    linear: TransitionModel = field(repr=False)

    def __post_init__(self) -> None:
        seq = tuple(check_int(s, "sequence entry", minimum=0) for s in self.sequence)
        object.__setattr__(self, "sequence", seq)
        for name in ("function", "state_function", "rootfinder", "guess", "output"):
            if not isinstance(getattr(self, name), ca.Function):
                kind = type(getattr(self, name)).__name__
                raise TypeError(f"{name} must be a casadi.Function, got {kind}")
        if not isinstance(self.linear, TransitionModel):
            raise TypeError(f"linear must be a TransitionModel, got {type(self.linear).__name__}")
        p = len(seq)
        if self.linear.order != p:
            raise DataError(f"sequence has {p} entries but linear has order {self.linear.order}")
        if self.function.n_in() != 2 or self.function.size_in(0) != (p, self.n_outputs) or \
                self.function.size_in(1) != (p, self.n_inputs):
            raise DataError(
                f"function must take Y ({p}, {self.n_outputs}) and U ({p}, {self.n_inputs}), got "
                f"{[self.function.size_in(i) for i in range(self.function.n_in())]}"
            )

    @property
    def order(self) -> int:
        """Order p (length of the windows)."""
        return len(self.sequence)

    @property
    def n_outputs(self) -> int:
        """Number r of outputs."""
        return self.linear.n_outputs

    @property
    def n_inputs(self) -> int:
        """Number q of inputs."""
        return self.linear.n_inputs

    def state(self, Y: Any, U: Any) -> np.ndarray:
        """Solve (5.60), ``H(xi, U) = Y``, for the state xi(t) (5.63).

        Parameters
        ----------
        Y : array_like, shape (p, r)
            Outputs ``y(t), ..., y(t+p-1)`` (``(p,)`` when r = 1).
        U : array_like, shape (p, q)
            Inputs ``u(t), ..., u(t+p-1)`` (``(p,)`` when q = 1); ``u(t+p-1)`` is
            not used by the observation map.

        Returns
        -------
        numpy.ndarray, shape (p,)

        Raises
        ------
        SolverError
            If the rootfinder does not converge (the window is too far from
            the origin for the implicit function (5.63) to be found).
        """
        Yw = _window(Y, "Y", self.order, self.n_outputs)
        Uw = _window(U, "U", self.order, self.n_inputs)
        x0 = self.guess(Yw, Uw)
        par = np.concatenate([Yw.ravel(order="F"), Uw.ravel(order="F")])
        xi = np.array(self.rootfinder(x0, par), dtype=float).ravel()
        stats = solver_stats(self.rootfinder)
        if not stats.get("success", False) or not np.all(np.isfinite(xi)):
            raise SolverError(
                f"rootfinder of sequence {self.sequence} did not solve H(xi, U) = Y "
                f"(status {stats.get('return_status', 'unknown')!r}); the window is probably "
                f"outside the neighbourhood of the origin where (5.63) exists"
            )
        return xi

    def predict(self, Y: Any, U: Any) -> np.ndarray:
        """Predict ``y(t+p)`` with (5.65).

        Parameters
        ----------
        Y : array_like, shape (p, r)
            Outputs ``y(t), ..., y(t+p-1)``.
        U : array_like, shape (p, q)
            Inputs ``u(t), ..., u(t+p-1)``.

        Returns
        -------
        numpy.ndarray, shape (r,)

        Raises
        ------
        SolverError
            If the state cannot be recovered, see :meth:`state`.
        """
        xi = self.state(Y, U)
        Uw = _window(U, "U", self.order, self.n_inputs)
        return np.array(self.output(xi, Uw), dtype=float).ravel()


_DEFAULT_OPTIONS = {
    "newton": {"abstol": 1e-13, "abstolStep": 1e-15, "max_iter": 100},
    "kinsol": {"abstol": 1e-13, "max_iter": 100},
}


def _build(
    sys: _NLSystem,
    lin_sys: tuple[list, list, np.ndarray],
    seq: tuple[int, ...],
    lin: TransitionModel,
    solver: str,
    init: str,
    options: dict,
) -> NonlinearTransitionModel:
    p, q, r = sys.n_states, sys.n_inputs, sys.n_outputs
    name = "_".join(str(s) for s in seq)
    xi = ca.SX.sym("xi", p)
    Y = ca.SX.sym("Y", p, r)
    U = ca.SX.sym("U", p, q)
    # Observation map (5.59)-(5.60) and prediction (5.64).
    x = xi
    H = []
    for k in range(p):
        H.append(sys.h(x))
        x = sys.f[seq[k]](x, U[k, :].T)
    y_next = sys.h(x)
    H = ca.vertcat(*H)
    Ystack = ca.vertcat(*[Y[k, :].T for k in range(p)])
    res = H - Ystack
    if r > 1:  # normal equations of the overdetermined observation map
        res = ca.mtimes(ca.jacobian(H, xi).T, res)
    par = ca.vertcat(ca.vec(Y), ca.vec(U))
    g = ca.Function(f"g_{name}", [xi, par], [res])
    rf = root_solver(f"rf_{name}", solver, g, {**options, "error_on_fail": False})
    # Start: the linear state estimate (5.37) of the linearised system, or zero.
    if init == "linear":
        xi0 = _linear_state_estimate(lin_sys, seq, Y, U)
    else:
        xi0 = ca.SX.zeros(p, 1)
    guess = ca.Function(f"guess_{name}", [Y, U], [xi0], ["Y", "U"], ["xi0"])
    output = ca.Function(f"out_{name}", [xi, U], [y_next], ["xi", "U"], ["y_next"])
    Ym, Um = ca.MX.sym("Y", p, r), ca.MX.sym("U", p, q)
    xi_star = rf(guess(Ym, Um), ca.vertcat(ca.vec(Ym), ca.vec(Um)))
    Phi = ca.Function(f"Phi_{name}", [Ym, Um], [xi_star], ["Y", "U"], ["xi"])
    F = ca.Function(f"F_{name}", [Ym, Um], [output(xi_star, Um)], ["Y", "U"], ["y_next"])
    return NonlinearTransitionModel(seq, F, Phi, rf, guess, output, lin)


def _linear_state_estimate(
    lin_sys: tuple[list, list, np.ndarray], seq: tuple[int, ...], Y: Any, U: Any
) -> Any:
    """``O^+ (Y - G U)`` of the linearised system, (5.37), as an SX expression."""
    As, Bs, C = lin_sys
    p = As[0].shape[0]
    rows, phi = [], np.eye(p)
    for k in range(p):
        rows.append(C @ phi)
        phi = As[seq[k]] @ phi
    O = np.vstack(rows)
    terms = []
    for k in range(p):
        yk = Y[k, :].T
        for j in range(k):
            M = Bs[seq[j]]
            for m in range(j + 1, k):
                M = As[seq[m]] @ M
            yk = yk - ca.mtimes(ca.DM(C @ M), U[j, :].T)
        terms.append(yk)
    return ca.mtimes(ca.DM(np.linalg.pinv(O)), ca.vertcat(*terms))


def nonlinear_transition_models(
    fs: Sequence[MapLike],
    h: MapLike,
    n_states: int,
    n_inputs: int = 1,
    *,
    solver: str = "newton",
    init: str = "linear",
    solver_options: Mapping[str, Any] | None = None,
    tol: float = DEFAULT_TOL,
) -> dict[tuple[int, ...], NonlinearTransitionModel]:
    """The exact input-output transition maps (5.65) of a switched nonlinear system.

    For every switching sequence, ``F(Y, U)`` solves the p-step observation
    equations (5.59)-(5.60), ``H(xi, U) = Y``, for the state with a CasADi
    rootfinder and evaluates (5.64). By the implicit function theorem this is
    well defined near the origin when the linearisation is uniformly observable
    (Assumption 5.2, Theorem 5.2).

    Parameters
    ----------
    fs, h, n_states, n_inputs
        As for :func:`linearize_switched`.
    solver : {"newton", "kinsol"}, default "newton"
        CasADi rootfinder plugin.
    init : {"linear", "zero"}, default "linear"
        Start of the rootfinder: the linear state estimate (5.37) of the
        linearisation, or the origin.
    solver_options : mapping, optional
        Options passed to ``casadi.rootfinder`` (override the defaults
        ``abstol=1e-13``, ``max_iter=100``).
    tol : float, default 1e-10
        Rank tolerance of Assumption 5.2.

    Returns
    -------
    dict
        ``{(sigma(t), ..., sigma(t+p-1)): NonlinearTransitionModel}``, ``N**p``
        entries; the thesis's ``F_{sigma(t+p-1)...sigma(t)}`` with modes from 1.

    Raises
    ------
    UnobservableError
        If the linearisation violates Assumption 5.2 for some sequence.
    DataError
        If the origin is not an equilibrium or a map has the wrong size.
    """
    solver = check_choice(solver, "solver", ("newton", "kinsol"))
    init = check_choice(init, "init", ("linear", "zero"))
    tol = check_real(tol, "tol", minimum=0.0)
    if solver_options is not None and not isinstance(solver_options, Mapping):
        raise TypeError(f"solver_options must be a mapping, got {type(solver_options).__name__}")
    options = {**_DEFAULT_OPTIONS[solver], **dict(solver_options or {})}
    sys = _parse(fs, h, n_states, n_inputs)
    As, Bs, C = _linearize(sys)
    linear = transition_models(As, Bs, C, tol=tol)  # checks Assumption 5.2 per sequence
    return {
        seq: _build(sys, (As, Bs, C), seq, linear[seq], solver, init, options)
        for seq in itertools.product(range(sys.n_modes), repeat=sys.n_states)
    }


def simulate_switched_nonlinear(
    fs: Sequence[MapLike],
    h: MapLike,
    n_states: int,
    u: Any,
    sigma: Any,
    x0: Any = None,
    *,
    n_inputs: int = 1,
    return_state: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Simulate the switched nonlinear system (5.51)-(5.52).

    Parameters
    ----------
    fs, h, n_states
        As for :func:`linearize_switched`.
    u : array_like, shape (T,) or (T, q)
        Inputs.
    sigma : array_like of int, shape (T,)
        Active mode at each time, numbered from 0.
    x0 : array_like, shape (p,), optional
        Initial state, zero by default.
    n_inputs : int, default 1
        Number q of inputs.
    return_state : bool, default False
        Also return the states.

    Returns
    -------
    y : numpy.ndarray, shape (T, r)
        ``y[t] = h(xi(t))``, on the time axis of ``u``.
    x : numpy.ndarray, shape (T + 1, p)
        States, only if ``return_state``.
    """
    sys = _parse(fs, h, n_states, n_inputs)
    uu = as_array(u, "u", ndim=(1, 2))
    uu = uu.reshape(-1, 1) if uu.ndim == 1 else uu
    if uu.shape[1] != sys.n_inputs:
        raise DataError(f"u must have shape (T, {sys.n_inputs}), got {np.shape(u)}")
    sig = as_array(sigma, "sigma", ndim=1)
    if sig.shape[0] != uu.shape[0]:
        raise DataError(f"sigma must have shape ({uu.shape[0]},) like u, got {sig.shape}")
    if np.any(sig != np.round(sig)) or np.any(sig < 0) or np.any(sig >= sys.n_modes):
        raise DataError(f"sigma must hold integer modes in 0..{sys.n_modes - 1}")
    x = np.zeros(sys.n_states) if x0 is None else as_array(x0, "x0", ndim=1)
    if x.shape != (sys.n_states,):
        raise DataError(f"x0 must have shape ({sys.n_states},), got {x.shape}")
    T = uu.shape[0]
    xs = np.empty((T + 1, sys.n_states))
    ys = np.empty((T, sys.n_outputs))
    xs[0] = x
    for t in range(T):
        ys[t] = np.array(sys.h(xs[t]), dtype=float).ravel()
        xs[t + 1] = np.array(sys.f[int(sig[t])](xs[t], uu[t]), dtype=float).ravel()
    return (ys, xs) if return_state else ys
