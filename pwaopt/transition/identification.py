"""The N**p-model identification set-up of section 5.5.2.

:func:`np_model_setup` gives the number ``N**p`` of models to identify, the
regressor orders, the switching sequences in the thesis's order (the N
no-switching sequences first, as in Table 5.1, then the transitions in
lexicographic order), and matches identified ARX parameters to sequences
when the transition models are known.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt._validation import as_array, check_int
from pwaopt.exceptions import DataError
from pwaopt.metrics import match_models
from pwaopt.transition.model import TransitionModel

__all__ = ["NpModelMatch", "NpModelSetup", "np_model_setup"]


@dataclass(frozen=True)
class NpModelMatch:
    """Identified models matched to switching sequences.

    Attributes
    ----------
    index : dict
        ``{sequence: row of theta_hat}``.
    theta : ndarray, shape (N**p, d)
        ``theta_hat`` reordered so that row k belongs to ``setup.keys[k]``.
    errors : ndarray, shape (N**p,)
        Largest absolute coefficient error of each matched model.
    max_error : float
        Largest of ``errors``.
    models : dict
        ``{sequence: TransitionModel}`` built from the identified
        coefficients (constant dropped), usable by :class:`TransitionController`.
    """

    index: dict
    theta: np.ndarray
    errors: np.ndarray
    max_error: float
    models: dict


@dataclass(frozen=True)
class NpModelSetup:
    """Set-up of the identification of a switched system with N**p models (section 5.5.2).

    Attributes
    ----------
    n_modes : int
        Number N of state-space subsystems.
    order : int
        Their order p.
    n_models : int
        ``N**p`` (Theorem 5.1).
    keys : tuple of tuple of int
        The switching sequences ``(sigma(t-p+1), ..., sigma(t))`` of the
        models of y(t+1), in the thesis's order: the N no-switching sequences
        ``(m, ..., m)`` first (models 1..N of Table 5.1), then the others in
        lexicographic order (for N = p = 2: ``(0, 0), (1, 1), (0, 1), (1, 0)``,
        i.e. (5.73)-(5.76)).
    na, nb : int
        Regressor orders of the ARX models: ``na = nb = p``
        (``x(t) = [y(t), ..., y(t-p+1), u(t), ..., u(t-p+1)]``).
    """

    n_modes: int
    order: int
    n_models: int
    keys: tuple
    na: int
    nb: int

    def true_theta(self, models: Mapping[tuple[int, ...], TransitionModel]) -> np.ndarray:
        """ARX parameters of the known models, one row per key, in the order of ``keys``.

        Parameters
        ----------
        models : mapping
            ``{sequence: TransitionModel}`` of a SISO system of order p, e.g.
            :func:`pwaopt.transition.transition_models`.

        Returns
        -------
        ndarray, shape (N**p, 2p)
            Rows ``[alpha_{p-1}, ..., alpha_0, beta_{p-1}, ..., beta_0]``, the
            coefficients of ``x(t)`` (:meth:`TransitionModel.arx_coefficients`).
        """
        if not isinstance(models, Mapping):
            raise TypeError(f"models must be a mapping {{sequence: TransitionModel}}, got {type(models).__name__}")
        rows = []
        for k in self.keys:
            if k not in models:
                raise DataError(f"models lacks the sequence {k} (need the {self.n_models} keys of the set-up)")
            tm = models[k]
            if not isinstance(tm, TransitionModel):
                raise TypeError(f"models[{k}] must be a TransitionModel, got {type(tm).__name__}")
            if tm.order != self.order or tm.n_outputs != 1 or tm.n_inputs != 1:
                raise DataError(
                    f"models[{k}] must be a SISO model of order p={self.order}, got order "
                    f"{tm.order}, {tm.n_outputs} output(s), {tm.n_inputs} input(s)"
                )
            rows.append(tm.arx_coefficients().ravel())
        return np.vstack(rows)

    def match(
        self, theta_hat: Any, models: Mapping[tuple[int, ...], TransitionModel], *, affine: bool = False
    ) -> NpModelMatch:
        """Match identified ARX models to switching sequences, knowing the transition models.

        The one-to-one assignment minimising the total squared coefficient
        error (:func:`pwaopt.metrics.match_models`).

        Parameters
        ----------
        theta_hat : array_like, shape (N**p, 2p) or (N**p, 2p + 1)
            Identified parameters, rows in any order (e.g. ``lgm(...).theta``),
            columns the coefficients of ``x(t)`` with ``na = nb = p``.
        models : mapping
            The known ``{sequence: TransitionModel}``.
        affine : bool, default False
            ``theta_hat`` has a last constant column (regressor ``[x; 1]``),
            compared with the true constant 0.

        Returns
        -------
        NpModelMatch

        Raises
        ------
        DataError
            If ``theta_hat`` does not hold ``N**p`` rows of the right width.
        """
        if not isinstance(affine, bool):
            raise TypeError(f"affine must be a bool, got {type(affine).__name__}")
        th = as_array(theta_hat, "theta_hat", ndim=2)
        d = 2 * self.order + (1 if affine else 0)
        if th.shape != (self.n_models, d):
            raise DataError(
                f"theta_hat must have shape ({self.n_models}, {d}) (N**p = {self.n_models} models "
                f"of na = nb = {self.order}{' plus a constant' if affine else ''}), got {th.shape}"
            )
        true = self.true_theta(models)
        if affine:
            true = np.column_stack([true, np.zeros(self.n_models)])
        perm = match_models(th, true)
        theta = th[perm]
        errors = np.max(np.abs(theta - true), axis=1)
        p = self.order
        built = {}
        for k, row in zip(self.keys, theta):
            alpha = [np.array([[row[p - 1 - i]]]) for i in range(p)]
            beta = [np.array([[row[2 * p - 1 - i]]]) for i in range(p)]
            built[k] = TransitionModel(k, alpha, beta)
        return NpModelMatch(
            index={k: int(i) for k, i in zip(self.keys, perm)},
            theta=theta,
            errors=errors,
            max_error=float(errors.max()),
            models=built,
        )


def np_model_setup(n_modes: int, order: int) -> NpModelSetup:
    """Set up the identification of N**p input-output models, section 5.5.2.

    Parameters
    ----------
    n_modes : int
        Number N >= 1 of state-space subsystems.
    order : int
        Their order p >= 1.

    Returns
    -------
    NpModelSetup
        ``n_models = N**p``, the ``keys`` in the thesis's order, ``na = nb = p``,
        and :meth:`NpModelSetup.match` to map identified models to sequences.

    Examples
    --------
    >>> s = np_model_setup(2, 2)
    >>> s.n_models, s.keys
    (4, ((0, 0), (1, 1), (0, 1), (1, 0)))
    """
    N = check_int(n_modes, "n_modes", minimum=1)
    p = check_int(order, "order", minimum=1)
    if N**p > 100_000:
        raise DataError(f"N**p = {N}**{p} = {N**p} models is too many to identify")
    stays = [(m,) * p for m in range(N)]
    others = [k for k in itertools.product(range(N), repeat=p) if len(set(k)) > 1]
    keys = tuple(stays + others)
    return NpModelSetup(n_modes=N, order=p, n_models=N**p, keys=keys, na=p, nb=p)
