"""RBF-kernel support-vector mode classifier (``"svm"``).

scikit-learn's multi-class ``SVC`` votes one-vs-one, and its
``decision_function_shape="ovr"`` output is derived from those votes: a
piecewise-constant function plus a small correction, not a smooth score, and
unusable as an NLP constraint.  This classifier therefore trains one binary
RBF ``SVC`` per trained mode, mode against the rest (scikit-learn's
``OneVsRestClassifier``), and its score of mode ``k`` is that machine's
decision function, a smooth kernel expansion::

    f_k(z) = sum_i a_ik exp(-gamma ||z - sv_i||^2) + b_k.

``predict`` is the argmax of these scores, as ``OneVsRestClassifier.predict``
is.  The support vectors of all machines are stored once (their union), with
one coefficient column per mode.  ``gamma="scale"`` is resolved at fit time to
``1 / (n_features * var(Z))`` of the standardised data (1 for constant data),
as scikit-learn does, and stored as a number.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
import sklearn
from scipy.spatial.distance import cdist
from sklearn.multiclass import OneVsRestClassifier
from sklearn.svm import SVC

from pwaopt._validation import check_real
from pwaopt.classifiers._decode import decode_array, decode_real
from pwaopt.classifiers._inputs import sklearn_seed
from pwaopt.classifiers.base import Classifier

__all__ = ["DEFAULT_C", "DEFAULT_GAMMA", "SVMClassifier"]

DEFAULT_C: float = 1.0
DEFAULT_GAMMA: str | float = "scale"


class SVMClassifier(Classifier):
    """Mode classifier by one-vs-rest RBF support-vector machines.

    Parameters
    ----------
    n_classes : int, optional
        Total number of modes (may instead be given to :meth:`fit`).
    C : float, default 1.0
        Penalty of margin violations.
    gamma : {"scale", "auto"} or float, default "scale"
        RBF width on the *standardised* regressor: ``"scale"`` is
        ``1 / (n_features * var(Z))``, ``"auto"`` is ``1 / n_features``.
    tol : float, default 1e-3
        Stopping tolerance of libsvm.
    random_state : int, numpy Generator or None
        Passed to ``SVC`` (which is deterministic without probability
        estimates); kept for a uniform interface.

    Attributes
    ----------
    gamma_ : float
        The RBF width used.
    support_vectors_ : ndarray of shape (n_sv, n_features_in_)
        Union of the support vectors, in standardised coordinates.

    Notes
    -----
    With two trained modes a single machine ``f`` is trained and the scores
    are ``(-f, f)``.  See :class:`pwaopt.classifiers.base.Classifier` for the
    other attributes.
    """

    kind = "svm"
    is_linear = False
    _binary_factor = 1.0

    def __init__(
        self,
        n_classes: int | None = None,
        *,
        C: float = DEFAULT_C,
        gamma: str | float = DEFAULT_GAMMA,
        tol: float = 1e-3,
        random_state: Any = None,
    ) -> None:
        self.n_classes = n_classes
        self.C = C
        self.gamma = gamma
        self.tol = tol
        self.random_state = random_state

    def _resolve_gamma(self, Z: np.ndarray) -> float:
        if isinstance(self.gamma, str):
            if self.gamma == "scale":
                var = float(Z.var())
                return 1.0 / (Z.shape[1] * var) if var > 0 else 1.0
            if self.gamma == "auto":
                return 1.0 / Z.shape[1]
            raise ValueError(
                f"gamma must be 'scale', 'auto' or a positive float, got {self.gamma!r}"
            )
        return check_real(self.gamma, "gamma", minimum=0.0, strict=True)

    def _fit_estimator(
        self,
        Z: np.ndarray,
        y: np.ndarray,
        present: np.ndarray,
        sample_weight: np.ndarray | None = None,
    ) -> tuple[Any, np.ndarray, np.ndarray]:
        gamma = self._resolve_gamma(Z)
        svc = SVC(
            kernel="rbf",
            C=self.C,
            gamma=gamma,
            tol=self.tol,
            random_state=sklearn_seed(self.random_state),
        )
        if sample_weight is None:
            est = OneVsRestClassifier(svc).fit(Z, y)
        else:
            # OneVsRestClassifier passes sample_weight on only through metadata
            # routing; config_context enables it for this call alone (thread-local,
            # restored on exit), so no global scikit-learn setting changes.
            with sklearn.config_context(enable_metadata_routing=True):
                est = OneVsRestClassifier(svc.set_fit_request(sample_weight=True))
                est.fit(Z, y, sample_weight=sample_weight)
        machines = est.estimators_
        idx = np.unique(np.concatenate([m.support_ for m in machines]))
        coef = np.zeros((idx.size, len(machines)))
        for k, m in enumerate(machines):
            coef[np.searchsorted(idx, m.support_), k] = m.dual_coef_[0]
        bias = np.array([m.intercept_[0] for m in machines])
        self.gamma_ = gamma
        self.support_vectors_ = Z[idx].copy()
        return est, coef, bias

    def _fit_constant(self, Z: np.ndarray) -> int:
        self.gamma_ = self._resolve_gamma(Z)
        self.support_vectors_ = np.zeros((0, Z.shape[1]))
        return 0

    def _features(self, Z: np.ndarray) -> np.ndarray:
        if self.support_vectors_.shape[0] == 0:
            return np.zeros((Z.shape[0], 0))
        return np.exp(-self.gamma_ * cdist(Z, self.support_vectors_, "sqeuclidean"))

    def _features_casadi(self, z: Any) -> Any:
        sv = self.support_vectors_
        diff = ca.repmat(z.T, sv.shape[0], 1) - ca.DM(sv)
        return ca.exp(-self.gamma_ * ca.sum2(diff * diff))

    def _kind_to_dict(self) -> dict[str, Any]:
        return {"gamma": float(self.gamma_), "support_vectors": self.support_vectors_.tolist()}

    def _kind_from_dict(self, d: Mapping[str, Any], n_features: int) -> int:
        self.gamma_ = decode_real(d, "gamma", positive=True)
        self.support_vectors_ = decode_array(d, "support_vectors", (None, n_features))
        return self.support_vectors_.shape[0]
