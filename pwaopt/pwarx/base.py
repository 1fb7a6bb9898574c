"""What the hard and the smooth PWARX models share: :class:`PWARXModelBase`.

Both models predict ``y(t+1)`` from the regressor ``phi(t) = [x(t); 1]``
(3.3) and the classifier's scores ``s`` of x(t) or x~(t) ((3.9)-(3.10)):
:class:`~pwaopt.pwarx.PWARX` takes the submodel of ``argmax s``,
:class:`~pwaopt.pwarx.SmoothPWARX` the ``softmax(s / tau)`` mixture.  The
base holds everything that does not depend on that choice: the regressor
layout, the argument checks, the one-step prediction of a record, the free
run (the gate is the subclass's :meth:`~PWARXModelBase._gate`), the Fit
(3.27) score, and the file glue (:meth:`~PWARXModelBase.to_dict`,
:meth:`~PWARXModelBase.save`, :meth:`~PWARXModelBase.load` through the codec
:mod:`pwaopt.pwarx.model_file`).

A subclass sets ``na``, ``nb``, ``regressor``, ``output_limits`` and, once
fitted, ``theta_``, ``classifier_``, ``n_u_`` and ``divergence_bound_``; it
implements :meth:`~PWARXModelBase.predict_from_regressors` and
:meth:`~PWARXModelBase._gate`, and is bound to its file format with
:func:`~pwaopt.pwarx.model_file.model_class`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from pwaopt._validation import check_limits, check_real
from pwaopt.exceptions import DataError, NotFittedError
from pwaopt.pwarx.kernels import (
    check_free_run,
    check_regressors,
    free_run,
    predict_record,
    score_record,
)
from pwaopt.pwarx.layout import RegressorLayout, regressor_layout
from pwaopt.pwarx.model_file import model_to_dict, read_model, write_json

if TYPE_CHECKING:
    from typing_extensions import Self

__all__ = ["PWARXModelBase", "check_divergence_bound"]


def check_divergence_bound(value: Any) -> float | None:
    """A model's ``divergence_bound_``: ``None`` (unknown) or a positive float, else a TypeError/ValueError."""
    return None if value is None else check_real(value, "divergence_bound", minimum=0.0, strict=True)


class PWARXModelBase:
    """Common base of :class:`~pwaopt.pwarx.PWARX` and :class:`~pwaopt.pwarx.SmoothPWARX` (module docstring)."""

    #: The ``"format"`` field of this class's model files (set by :func:`~pwaopt.pwarx.model_file.model_class`).
    file_format: ClassVar[str]
    #: How to obtain a fitted model, for the NotFittedError message.
    fitted_by: ClassVar[str] = "fit it or load it"

    na: int
    nb: int
    regressor: str
    output_limits: Any
    theta_: np.ndarray
    n_u_: int
    n_models: int

    # ------------------------------------------------------------ checks
    @property
    def limits(self) -> tuple[float, float]:
        """``output_limits`` as floats, ``(-inf, inf)`` when there are none."""
        return check_limits(self.output_limits, "output_limits")

    def _structure(self) -> tuple[int, int, int, str]:
        """``(n_models, na, nb, regressor)`` as the parameters say now."""
        return int(self.n_models), int(self.na), int(self.nb), str(self.regressor)

    def _record_structure(self) -> None:
        """Remember the parameters the fitted attributes were made with (called wherever a model is fitted)."""
        self.fitted_structure_ = self._structure()

    def _check_fitted(self) -> None:
        if not hasattr(self, "theta_"):
            raise NotFittedError(f"this {type(self).__name__} is not fitted yet: {self.fitted_by}")
        fitted = getattr(self, "fitted_structure_", None)
        if fitted is not None and fitted != self._structure():
            names = ("n_models", "na", "nb", "regressor")
            changed = ", ".join(f"{k} {a!r} -> {b!r}" for k, a, b in zip(names, fitted, self._structure()) if a != b)
            raise NotFittedError(
                f"this {type(self).__name__} was fitted with other parameters ({changed} since): fit it again, "
                "or set them back")

    def _check_u(self, U: np.ndarray) -> None:
        if U.shape[1] != self.n_u_:
            raise DataError(f"u must have {self.n_u_} input column(s) (n_u_), got shape {U.shape}")

    def _check_x(self, X: Any) -> np.ndarray:
        return check_regressors(X, self.regressor_layout)

    # ------------------------------------------------------------ layout
    @property
    def regressor_layout(self) -> RegressorLayout:
        """The :class:`~pwaopt.pwarx.RegressorLayout` of the fitted model (where u(t) sits in x, ...)."""
        self._check_fitted()
        return regressor_layout(self.na, self.nb, self.n_u_, self.regressor)

    @property
    def n_start(self) -> int:
        """Number of initial outputs a free run needs: ``max(na, nb, 1)``."""
        return max(int(self.na), int(self.nb), 1)

    def classifier_input(self, X: Any) -> np.ndarray:
        """Select the classifier's input (x or x~, (3.11) or (3.13)) from standard regressor rows.

        Parameters
        ----------
        X : array_like of shape (n, n_x)
            Standard regressors x(t).

        Returns
        -------
        ndarray of shape (n, n_classifier)
        """
        return self._check_x(X)[:, self.regressor_layout.classifier_index]

    # ------------------------------------------------------------ prediction
    def predict_from_regressors(self, X: Any) -> np.ndarray:
        """One-step predictions of standard regressor rows (implemented by the subclass)."""
        raise NotImplementedError

    def _gate(self) -> Callable[[np.ndarray, np.ndarray], float]:
        """``output(s, x)``: y(t+1) from the scores ``s`` and the regressor ``x`` (implemented by the subclass)."""
        raise NotImplementedError

    def predict(self, u: Any, y: Any) -> np.ndarray:
        """One-step-ahead prediction of a record: ``y_hat(t+1)`` from phi(t) (3.3) of the measured data.

        Parameters
        ----------
        u : array_like of shape (T,) or (T, n_u)
        y : array_like of shape (T,) or (T, 1)
            Measured outputs, used to build the regressors.

        Returns
        -------
        ndarray of the shape of ``y``
            ``y_hat[t]`` predicts ``y[t]`` from data up to ``t - 1``; the first
            ``max(na, nb)`` entries are NaN (no regressor exists).

        Raises
        ------
        DataError
            On NaN, mismatched lengths, a wrong number of inputs or a record
            too short to form a regressor.
        """
        self._check_fitted()
        return predict_record(self, u, y)

    def simulate(self, u: Any, y_init: Any) -> np.ndarray:
        """Free-run simulation: the model's own past outputs feed its regressor.

        Parameters
        ----------
        u : array_like of shape (T,) or (T, n_u)
            Input record.
        y_init : array_like of shape (n_start,)
            The first ``max(na, nb)`` outputs y(0), ..., y(n_start - 1)
            (past inputs come from ``u``).

        Returns
        -------
        ndarray of shape (T,)
            ``y[:n_start] = y_init``, then y(t+1) of phi(t) (3.3) built from
            simulated outputs, gated by the scores of x(t) or x~(t).

        Warns
        -----
        DivergenceWarning
            At the first sample whose output is not finite or exceeds
            ``divergence_bound_`` (1e3 times the largest training ``|y|``)
            in magnitude, naming that sample; it and the rest of the output
            are NaN (never a huge number returned silently).
        """
        self._check_fitted()
        U, y0 = check_free_run(self, u, y_init)
        return free_run(self, U, y0, self._gate())

    def score(self, u: Any, y: Any, kind: str = "one-step") -> float:
        """Fit (3.27) in percent of the model on a record.

        Parameters
        ----------
        u, y : array_like
            Test record (as for :meth:`predict`).
        kind : {"one-step", "simulation"}, default "one-step"
            One-step-ahead predictions, or a free run started from the first
            ``max(na, nb)`` measured outputs.  Both are scored on the
            samples ``t >= max(na, nb)``.

        Returns
        -------
        float
            ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)``; ``-inf`` when the
            free run diverged.
        """
        self._check_fitted()
        return score_record(self, u, y, kind)

    # ------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """The JSON document of :meth:`save` (its format :attr:`file_format`, with its ``sha256`` checksum)."""
        self._check_fitted()
        return model_to_dict(self)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the fitted model as versioned JSON with a SHA-256 checksum (no pickle).

        The file holds the format name and version, every parameter, theta,
        the classifier's :meth:`~pwaopt.classifiers.Classifier.to_dict` and
        what the model class adds (:mod:`pwaopt.pwarx.model_file`); ``sha256``
        is the hash of the canonical JSON (sorted keys, no spaces) of
        everything else, so :meth:`load` detects any change.  Floats are
        written exactly; the file is written atomically.
        """
        write_json(self.to_dict(), path)

    @classmethod
    def from_dict(cls, doc: Any) -> Self:
        """Rebuild a model from :meth:`to_dict` output (checks as :meth:`load`)."""
        raise NotImplementedError

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Self:
        """Read a model written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        ModelFileError
            If the file is not strict JSON (NaN/Infinity, repeated keys), lacks
            or has unknown entries, has an unknown format or version, a
            checksum that does not match its content (tampered or corrupted),
            wrong shapes or non-finite numbers; the message names the file.
        """
        return read_model(path, cls.from_dict)
