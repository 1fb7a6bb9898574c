"""The result of chapter 5: one input-output model (5.39) of a switched system, numeric or symbolic."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Union

import casadi as ca
import numpy as np

from pwaopt._validation import as_array, check_int, check_real
from pwaopt.exceptions import DataError

__all__ = ["Matrix", "TransitionModel", "is_casadi"]

Matrix = Union[np.ndarray, ca.SX]


def is_casadi(value: Any) -> bool:
    """Whether ``value`` is a CasADi matrix (SX, DM or MX)."""
    return isinstance(value, (ca.SX, ca.DM, ca.MX))


def _coefficient(value: Any, name: str, symbolic: bool) -> Matrix:
    """Return a read-only 2-D float array, or an SX matrix when ``symbolic``."""
    if isinstance(value, ca.MX):
        raise TypeError(f"{name} must be numeric or casadi.SX, got casadi.MX")
    if symbolic:
        return ca.SX(value) if not isinstance(value, ca.SX) else value
    arr = as_array(np.array(value) if isinstance(value, ca.DM) else value, name, ndim=2)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class TransitionModel:
    """One input-output model (5.39) of a switched linear system.

    .. math::

        y(t+p) = \\sum_{i=0}^{p-1} \\alpha_i y(t+i) + \\sum_{i=0}^{p-1} \\beta_i u(t+i)

    Parameters
    ----------
    sequence : tuple of int
        Switching sequence ``(sigma(t), ..., sigma(t+p-1))``, modes numbered from
        0. With one output matrix per subsystem it also holds ``sigma(t+p)``.
    alpha : list of p arrays, each (r, r)
        Coefficients of ``y(t), ..., y(t+p-1)``.
    beta : list of p arrays, each (r, q)
        Coefficients of ``u(t), ..., u(t+p-1)``.

    Notes
    -----
    Numeric coefficients are stored as read-only float arrays. Symbolic ones
    (from ``transition_models(..., symbolic=True)``) are ``casadi.SX``
    matrices; :meth:`numeric` substitutes values for their symbols.
    """

    sequence: tuple[int, ...]
    alpha: list
    beta: list

    def __post_init__(self) -> None:
        seq = self.sequence
        if isinstance(seq, (str, bytes)) or not isinstance(seq, Sequence):
            raise TypeError(f"sequence must be a tuple of mode indices, got {type(seq).__name__}")
        seq = tuple(check_int(s, "sequence entry", minimum=0) for s in seq)
        alpha, beta = list(self.alpha), list(self.beta)
        p = len(alpha)
        if p < 1 or len(beta) != p:
            raise DataError(
                f"alpha and beta must hold the same number p >= 1 of matrices, "
                f"got {len(alpha)} and {len(beta)}"
            )
        if len(seq) not in (p, p + 1):
            raise DataError(f"sequence must have p={p} (or p+1) entries, got {len(seq)}")
        symbolic = any(isinstance(m, ca.SX) for m in alpha + beta)
        alpha = [_coefficient(a, f"alpha[{i}]", symbolic) for i, a in enumerate(alpha)]
        beta = [_coefficient(b, f"beta[{i}]", symbolic) for i, b in enumerate(beta)]
        r = alpha[0].shape[0]
        q = beta[0].shape[1]
        for i, a in enumerate(alpha):
            if tuple(a.shape) != (r, r):
                raise DataError(f"alpha[{i}] must have shape ({r}, {r}), got {tuple(a.shape)}")
        for i, b in enumerate(beta):
            if tuple(b.shape) != (r, q):
                raise DataError(f"beta[{i}] must have shape ({r}, {q}), got {tuple(b.shape)}")
        object.__setattr__(self, "sequence", seq)
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "beta", beta)

    # -- sizes --------------------------------------------------------------
    @property
    def order(self) -> int:
        """Number ``p`` of past outputs and inputs (the state dimension)."""
        return len(self.alpha)

    @property
    def n_outputs(self) -> int:
        """Number ``r`` of outputs."""
        return int(self.alpha[0].shape[0])

    @property
    def n_inputs(self) -> int:
        """Number ``q`` of inputs."""
        return int(self.beta[0].shape[1])

    @property
    def is_symbolic(self) -> bool:
        """Whether the coefficients are ``casadi.SX`` expressions."""
        return isinstance(self.alpha[0], ca.SX)

    # -- use ----------------------------------------------------------------
    def _window(self, value: Any, name: str, width: int) -> np.ndarray:
        arr = as_array(value, name, ndim=(1, 2))
        if arr.ndim == 1 and width == 1:
            arr = arr.reshape(-1, 1)
        if arr.shape != (self.order, width):
            raise DataError(
                f"{name} must have shape ({self.order}, {width})"
                f"{' or (' + str(self.order) + ',)' if width == 1 else ''}, got {arr.shape}"
            )
        return arr

    def predict(self, Y: Any, U: Any) -> Any:
        """Predict ``y(t+p)`` with (5.39).

        Parameters
        ----------
        Y : array_like, shape (p, r)
            Outputs ``y(t), ..., y(t+p-1)`` (shape ``(p,)`` allowed when r = 1).
        U : array_like, shape (p, q)
            Inputs ``u(t), ..., u(t+p-1)`` (shape ``(p,)`` allowed when q = 1).

        Returns
        -------
        numpy.ndarray, shape (r,)
            ``y(t+p)``. For a symbolic model, a ``casadi.SX`` column of length r
            (``Y`` and ``U`` may then be ``casadi.SX`` too).
        """
        if self.is_symbolic:
            Ys, Us = ca.SX(Y), ca.SX(U)
            if Ys.shape == (self.order * self.n_outputs, 1) and self.n_outputs == 1:
                Ys = Ys.reshape((self.order, 1))
            if Us.shape == (self.order * self.n_inputs, 1) and self.n_inputs == 1:
                Us = Us.reshape((self.order, 1))
            if Ys.shape != (self.order, self.n_outputs) or Us.shape != (self.order, self.n_inputs):
                raise DataError(
                    f"Y must be ({self.order}, {self.n_outputs}) and U ({self.order}, "
                    f"{self.n_inputs}), got {Ys.shape} and {Us.shape}"
                )
            out = ca.SX.zeros(self.n_outputs, 1)
            for i in range(self.order):
                out += ca.mtimes(self.alpha[i], Ys[i, :].T) + ca.mtimes(self.beta[i], Us[i, :].T)
            return out
        Yw = self._window(Y, "Y", self.n_outputs)
        Uw = self._window(U, "U", self.n_inputs)
        out = np.zeros(self.n_outputs)
        for i in range(self.order):
            out += self.alpha[i] @ Yw[i] + self.beta[i] @ Uw[i]
        return out

    def arx_coefficients(self) -> np.ndarray:
        """Coefficients in the regressor order of :mod:`pwaopt.regressors`.

        Returns
        -------
        numpy.ndarray, shape (r, p*r + p*q)
            ``[alpha_{p-1}, ..., alpha_0, beta_{p-1}, ..., beta_0]``, i.e. the
            coefficients of ``x(t+p-1) = [y(t+p-1), ..., y(t), u(t+p-1), ..., u(t)]``
            (``na = nb = p``) that predicts ``y(t+p)``.
        """
        if self.is_symbolic:
            raise TypeError("arx_coefficients needs a numeric model; call numeric() first")
        return np.hstack(list(reversed(self.alpha)) + list(reversed(self.beta)))

    def numeric(self, values: Mapping[Any, float]) -> TransitionModel:
        """Substitute values for the symbols of a symbolic model.

        Parameters
        ----------
        values : mapping
            Keys are ``casadi.SX`` symbols or their names (e.g. ``"a11"``);
            values are floats. Every symbol must be given.

        Returns
        -------
        TransitionModel
            The same model with numeric coefficients.
        """
        if not self.is_symbolic:
            return self
        names = {}
        for key, val in values.items():
            nm = key.name() if isinstance(key, ca.SX) else str(key)
            names[nm] = check_real(val, f"values[{nm!r}]")
        mats = self.alpha + self.beta
        syms = ca.symvar(ca.vertcat(*[ca.vec(m) for m in mats]))
        missing = [s.name() for s in syms if s.name() not in names]
        if missing:
            raise DataError(f"values misses symbol(s) {', '.join(missing)}")
        fun = ca.Function("coeffs", [ca.vertcat(*syms)] if syms else [ca.SX(0, 1)], mats)
        out = fun(ca.DM([names[s.name()] for s in syms]) if syms else ca.DM(0, 1))
        out = out if isinstance(out, (list, tuple)) else [out]
        arrs = [np.array(o) for o in out]
        p = self.order
        return TransitionModel(self.sequence, arrs[:p], arrs[p:])
