"""Base class of the plant catalogue: a plant built from CasADi ``Function`` s.

Every plant of :mod:`pwaopt.models` is a :class:`CasadiPlant`, holding

* ``f(x, u, mode) -> x_next``: the state update.  ``mode`` is a numeric
  (scalar) input; only randomly switched plants read it, piecewise-affine and
  nonlinear plants select their branch inside the graph with
  ``casadi.if_else``;
* ``h(x) -> y``: the output map;
* for piecewise-affine plants, ``mode_function(x, u) -> mode``, the active
  region (numbered from 0).

:meth:`CasadiPlant.simulate` runs the recursion with ``Function.mapaccum`` in
chunks of :data:`CHUNK` steps, which is much faster than stepping in Python
and avoids the cost of building one ``mapaccum`` of the whole horizon.

The registry used by ``pwaopt.models.get`` lives here too: each plant class is
registered with the :func:`register` decorator.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import casadi as ca
import numpy as np

from pwaopt._registry import Registry
from pwaopt._validation import as_array, as_signal, check_real, mode_sequence
from pwaopt.exceptions import DataError

__all__ = [
    "CHUNK",
    "REGISTRY",
    "CasadiPlant",
    "SimulationResult",
    "register",
    "select",
]

#: Number of steps evaluated by one call of the cached ``mapaccum`` function.
CHUNK = 4096

#: Plant classes by catalogue name, filled by :func:`register`.
REGISTRY: Registry[type[CasadiPlant]] = Registry("plant")

_SWITCHING = ("none", "state", "random")

P = TypeVar("P", bound="type[CasadiPlant]")


def register(name: str) -> Callable[[P], P]:
    """Class decorator adding a plant class to the catalogue under ``name``."""

    def decorate(cls: P) -> P:
        REGISTRY.add(name, cls)
        cls.name = name
        return cls

    return decorate


def select(mode: ca.SX, branches: Sequence[ca.SX]) -> ca.SX:
    """Return ``branches[mode]`` as a CasADi expression of a numeric ``mode``.

    The mode is rounded to the nearest integer; values below 0 select the
    first branch and values above ``len(branches) - 1`` the last.
    """
    out = branches[-1]
    for m in range(len(branches) - 2, -1, -1):
        out = ca.if_else(mode < m + 0.5, branches[m], out)
    return out


@dataclass(frozen=True)
class SimulationResult:
    """Result of :meth:`CasadiPlant.simulate` with ``return_state=True``.

    Attributes
    ----------
    y : ndarray of shape (T,) or (T, n_y)
        Outputs y(0), ..., y(T-1), measurement noise included.
    x : ndarray of shape (T, n_x)
        States x(0), ..., x(T-1).
    mode : ndarray of int, shape (T,), or None
        Subsystem active at each step (numbered from 0), ``None`` for an
        unswitched plant.
    """

    y: np.ndarray
    x: np.ndarray
    mode: np.ndarray | None


class CasadiPlant:
    """A discrete-time plant x(t+1) = f(x(t), u(t), sigma(t)), y(t) = h(x(t)).

    Implements :class:`pwaopt.plant.Plant`.  Subclasses build the CasADi
    functions and pass them to this constructor.

    Parameters
    ----------
    f : casadi.Function
        ``f(x, u, mode) -> x_next`` with ``x`` (n_x,), ``u`` (n_u,), scalar ``mode``.
    h : casadi.Function
        ``h(x) -> y`` with ``y`` (n_y,).
    x0 : array_like of shape (n_x,)
        Initial state.
    ts : float, default 1.0
        Sampling time in seconds.
    n_modes : int, optional
        Number of subsystems (switched and piecewise-affine plants).
    switching : {"none", "state", "random"}, default "none"
        How the subsystem is chosen: not at all, by the state and input
        (``mode_function``), or by an external random signal.
    mode_function : casadi.Function, optional
        ``g(x, u) -> mode`` for ``switching="state"``.
    process_noise_gain : array_like of shape (n_x,), optional
        Direction in which the equation error of ``simulate(process_noise=...)``
        enters the state.  Plants without one reject ``process_noise > 0``.

    Attributes
    ----------
    name, equation : str
        Catalogue name and the thesis equation the plant implements.
    default_input_range : tuple of float or None
        Range of the uniform random input used by the thesis, where it gives one.
    true_theta : ndarray of shape (n_modes, d) or None
        Known ARX parameters in pwaopt's regressor order
        ``[y(t)..y(t-na+1), u(t)..u(t-nb+1), 1]`` (no constant when
        ``affine`` is False).
    na, nb : int or None
        Orders of ``true_theta``.
    affine : bool or None
        Whether ``true_theta`` has the constant column.
    smooth_output : casadi.Function or None
        ``y = smooth_output(x)``, a differentiable surrogate of ``h`` where
        ``h`` is not (a quantised measurement, whose gradient is zero), for
        gradient-based control on the plant itself
        (:class:`pwaopt.control.OracleNMPC` tracks it); ``None`` when ``h``
        serves.
    """

    name: ClassVar[str] = ""
    equation: ClassVar[str] = ""
    default_input_range: tuple[float, float] | None = None
    true_theta: np.ndarray | None = None
    na: int | None = None
    nb: int | None = None
    affine: bool | None = None
    smooth_output: ca.Function | None = None

    def __init__(
        self,
        *,
        f: ca.Function,
        h: ca.Function,
        x0: Any,
        ts: float = 1.0,
        n_modes: int | None = None,
        switching: str = "none",
        mode_function: ca.Function | None = None,
        process_noise_gain: Any = None,
    ) -> None:
        if switching not in _SWITCHING:
            raise ValueError(f"switching must be one of {_SWITCHING}, got {switching!r}")
        if (switching == "none") != (n_modes is None):
            raise ValueError("n_modes must be given exactly for switched plants")
        if (switching == "state") != (mode_function is not None):
            raise ValueError("mode_function must be given exactly when switching='state'")
        self.f = f
        self.h = h
        self.mode_function = mode_function
        self.n_x = int(f.size1_in(0))
        self.n_u = int(f.size1_in(1))
        self.n_y = int(h.size1_out(0))
        self.ts = float(ts)
        self.n_modes = n_modes
        self.switching = switching
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (self.n_x,):
            raise ValueError(f"x0 must have shape ({self.n_x},), got {x0.shape}")
        self._x0 = x0
        if process_noise_gain is None:
            self._gain = None
        else:
            self._gain = np.asarray(process_noise_gain, dtype=float).reshape(self.n_x)
        self._step_fn = self._build_step()
        self._accum: dict[int, ca.Function] = {}

    # ------------------------------------------------------------------ graph
    def _build_step(self) -> ca.Function:
        """Step function ``(x, p) -> (x_next, y, mode)`` with ``p = [u; mode; w]``."""
        x = ca.SX.sym("x", self.n_x)
        p = ca.SX.sym("p", self.n_u + 2)
        u, m, w = p[: self.n_u], p[self.n_u], p[self.n_u + 1]
        x_next = self.f(x, u, m)
        if self._gain is not None:
            x_next = x_next + ca.DM(self._gain) * w
        if self.switching == "state":
            mode = self.mode_function(x, u)
        elif self.switching == "random":
            mode = m
        else:
            mode = ca.SX(0)
        return ca.Function("step", [x, p], [x_next, self.h(x), mode])

    def _mapaccum(self, n: int) -> ca.Function:
        fn = self._accum.get(n)
        if fn is None:
            fn = self._step_fn.mapaccum(f"simulate_{n}", n)
            self._accum[n] = fn
        return fn

    # --------------------------------------------------------------- protocol
    def initial_state(self) -> np.ndarray:
        """Return a copy of the initial state x(0), shape ``(n_x,)``."""
        return self._x0.copy()

    def step(self, x: Any, u: Any, mode: int | None = None) -> np.ndarray:
        """Return x(t+1) = f(x(t), u(t), sigma(t)).

        Parameters
        ----------
        x : array_like of shape (n_x,)
        u : float or array_like of shape (n_u,)
        mode : int, optional
            Required for a randomly switched plant (0 .. n_modes-1); must be
            ``None`` otherwise, since a piecewise-affine plant's mode follows
            from ``x`` and ``u``.

        Raises
        ------
        DataError
            On non-finite values or wrong shapes.
        ValueError
            On a missing, superfluous or out-of-range ``mode``.
        """
        xv = self._check_state(x, "x")
        uv = self._check_point_input(u)
        m = self._check_step_mode(mode)
        return np.asarray(self.f(xv, uv, m).full(), dtype=float).reshape(self.n_x)

    def output(self, x: Any) -> np.ndarray:
        """Return y(t) = h(x(t)), shape ``(n_y,)``."""
        xv = self._check_state(x, "x")
        return np.asarray(self.h(xv).full(), dtype=float).reshape(self.n_y)

    def mode_of(self, x: Any, u: Any) -> int | None:
        """Return the region active at (x, u) for a piecewise-affine plant, else ``None``."""
        if self.mode_function is None:
            return None
        xv = self._check_state(x, "x")
        uv = self._check_point_input(u)
        return int(round(float(self.mode_function(xv, uv))))

    # --------------------------------------------------------------- simulate
    def simulate(
        self,
        u: Any,
        *,
        x0: Any = None,
        noise: float = 0.0,
        process_noise: float = 0.0,
        random_state: Any = None,
        modes: Any = None,
        return_state: bool = False,
    ) -> np.ndarray | SimulationResult:
        """Simulate the plant over the input record ``u``.

        ``x(t+1) = f(x(t), u(t), sigma(t))`` and ``y(t) = h(x(t)) + e(t)`` for
        ``t = 0, ..., T-1``, so ``y`` shares the time axis of ``u`` and
        ``y[0]`` is the output of the initial state.

        Parameters
        ----------
        u : array_like of shape (T,) or (T, n_u)
            Input record, time along axis 0 (shape (T,) only when n_u = 1).
        x0 : array_like of shape (n_x,), optional
            Initial state; default :meth:`initial_state`.
        noise : float, default 0.0
            Standard deviation of white Gaussian measurement noise e(t) added
            to y (not fed back into the dynamics).
        process_noise : float, default 0.0
            Standard deviation of a white Gaussian equation error eta(t)
            entering the dynamics (e.g. the eta(t) of (3.18)); only plants
            in input-output (ARX) form support it, where it is added to
            y(t+1).
        random_state : None, int or numpy.random.Generator
            Source of the random modes and noises.  Draws are made in the
            order modes, process noise, measurement noise.
        modes : array_like of int, shape (T,), optional
            For a randomly switched plant, sigma(t) for each step (from 0);
            ``None`` draws equiprobable modes.  Must be ``None`` for other plants.
        return_state : bool, default False
            Return a :class:`SimulationResult` instead of the outputs.

        Returns
        -------
        ndarray of shape (T,) for a single-output plant, (T, n_y) otherwise,
        or a :class:`SimulationResult`.

        Raises
        ------
        DataError
            On non-finite or wrongly shaped ``u``, ``x0`` or ``modes``.
        ValueError
            On negative noise levels, ``modes`` given to a plant that is not
            randomly switched, or modes out of range.
        """
        U = self._check_input_record(u)
        T = U.shape[0]
        xk0 = self.initial_state() if x0 is None else self._check_state(x0, "x0")
        noise = check_real(noise, "noise", minimum=0.0)
        process_noise = check_real(process_noise, "process_noise", minimum=0.0)
        if process_noise > 0 and self._gain is None:
            raise ValueError(
                f"plant {self.name!r} is not in input-output form and has no process noise; "
                "use noise= for measurement noise"
            )
        rng = np.random.default_rng(random_state)
        m = self._resolve_modes(modes, T, rng)
        w = rng.standard_normal(T) * process_noise if process_noise > 0 else np.zeros(T)
        # row t of P is [u(t), sigma(t), eta(t)]: C order (T, k) is CasADi's (k, T)
        P = np.ascontiguousarray(np.column_stack([U, m.astype(float), w]))
        X_next = np.empty((T, self.n_x))
        Y = np.empty((T, self.n_y))
        M = np.empty(T)
        xk = np.array(xk0, dtype=float)
        evaluators: dict[int, Any] = {}
        for s in range(0, T, CHUNK):
            n = min(CHUNK, T - s)
            if n not in evaluators:
                evaluators[n] = self._mapaccum(n).buffer()
            buf, evaluate = evaluators[n]
            buf.set_arg(0, memoryview(xk))
            buf.set_arg(1, memoryview(P[s : s + n]))
            buf.set_res(0, memoryview(X_next[s : s + n]))
            buf.set_res(1, memoryview(Y[s : s + n]))
            buf.set_res(2, memoryview(M[s : s + n]))
            evaluate()
            xk = X_next[s + n - 1].copy()
        X = np.vstack([xk0[None, :], X_next[:-1]])

        if noise > 0:
            Y = Y + noise * rng.standard_normal(Y.shape)
        y_out = Y[:, 0].copy() if self.n_y == 1 else Y
        if not return_state:
            return y_out
        mode = None if self.switching == "none" else np.rint(M).astype(int)
        return SimulationResult(y=y_out, x=X, mode=mode)

    # ------------------------------------------------------------- validation
    def _check_state(self, x: Any, name: str) -> np.ndarray:
        xv = as_array(x, name, ndim=(0, 1)).reshape(-1)
        if xv.shape != (self.n_x,):
            raise DataError(
                f"{name} must have shape ({self.n_x},) for plant {self.name!r}, "
                f"got shape {np.shape(x)}"
            )
        return xv

    def _check_point_input(self, u: Any) -> np.ndarray:
        uv = as_array(u, "u", ndim=(0, 1)).reshape(-1)
        if uv.shape != (self.n_u,):
            raise DataError(
                f"u must be a scalar or have shape ({self.n_u},) for plant {self.name!r}, "
                f"got shape {np.shape(u)}"
            )
        return uv

    def _check_input_record(self, u: Any) -> np.ndarray:
        raw_shape = np.shape(u)
        U = as_signal(u, "u")
        if U.shape[0] < 1:
            raise DataError(f"u needs at least 1 sample, got shape {raw_shape}")
        if U.shape[1] != self.n_u or (len(raw_shape) == 1 and self.n_u != 1):
            want = "(T,) or (T, 1)" if self.n_u == 1 else f"(T, {self.n_u})"
            raise DataError(
                f"u must have shape {want} for plant {self.name!r}, got shape {raw_shape}"
            )
        return U

    def _check_step_mode(self, mode: Any) -> float:
        if self.switching != "random":
            if mode is not None:
                raise ValueError(
                    f"plant {self.name!r} is not randomly switched: its mode follows from "
                    f"the state and input, so mode must be None, got {mode!r}"
                )
            return 0.0
        if mode is None:
            raise ValueError(
                f"plant {self.name!r} is randomly switched: step needs mode in 0..{self.n_modes - 1}"
            )
        if isinstance(mode, bool) or not isinstance(mode, numbers.Integral):
            raise TypeError(f"mode must be an integer, got {type(mode).__name__}")
        if not 0 <= int(mode) < int(self.n_modes or 0):
            raise ValueError(f"mode must be in 0..{self.n_modes - 1}, got {mode}")
        return float(mode)

    def _resolve_modes(self, modes: Any, T: int, rng: np.random.Generator) -> np.ndarray:
        if self.switching != "random":
            if modes is not None:
                raise ValueError(
                    f"modes applies only to randomly switched plants; plant {self.name!r} "
                    f"({'piecewise affine' if self.switching == 'state' else 'unswitched'}) "
                    "determines its own mode"
                )
            return np.zeros(T, dtype=int)
        return mode_sequence(modes, T, int(self.n_modes or 0), rng)

    def __repr__(self) -> str:
        modes = "" if self.n_modes is None else f", n_modes={self.n_modes}"
        return (
            f"<{type(self).__name__} {self.name!r} ({self.equation}): n_u={self.n_u}, "
            f"n_y={self.n_y}, n_x={self.n_x}, ts={self.ts}{modes}>"
        )
