"""Linear mode classifiers: polyhedral regions (``"linear-svm"``, ``"logistic"``).

Both have affine scores ``s(x) = W x + b`` (:meth:`Classifier.linear_scores`
gives them in the original coordinates), so the region of every mode is a
polyhedron and Method IV becomes a set of QPs.

* ``"linear-svm"``: scikit-learn ``LinearSVC``, one-vs-rest (liblinear); the
  score of mode ``k`` is the decision function of "``k`` against the rest".
* ``"logistic"``: multinomial ``LogisticRegression`` (lbfgs); the scores are
  the logits before the softmax.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.svm import LinearSVC

from pwaopt.classifiers._inputs import sklearn_seed
from pwaopt.classifiers._lp import finish_piece
from pwaopt.classifiers.base import Classifier

__all__ = ["DEFAULT_C", "LinearClassifier", "LinearSVMClassifier", "LogisticClassifier"]

DEFAULT_C: float = 1.0
DEFAULT_SVM_MAX_ITER: int = 10_000
DEFAULT_LOGISTIC_MAX_ITER: int = 1000


class LinearClassifier(Classifier):
    """Common part of the linear kinds: the feature map is the identity."""

    is_linear = True
    is_polyhedral = True
    #: scikit-learn estimator class, built with ``C``, ``max_iter``, ``tol``, ``random_state``.
    _estimator: ClassVar[type]

    def _fit_constant(self, Z: np.ndarray) -> int:
        return Z.shape[1]

    def _features(self, Z: np.ndarray) -> np.ndarray:
        return Z

    def _features_casadi(self, z: Any) -> Any:
        return z

    def _kind_to_dict(self) -> dict[str, Any]:
        return {}

    def _kind_from_dict(self, d: Mapping[str, Any], n_features: int) -> int:
        return n_features

    def _fit_estimator(
        self,
        Z: np.ndarray,
        y: np.ndarray,
        present: np.ndarray,
        sample_weight: np.ndarray | None = None,
    ) -> tuple[Any, np.ndarray, np.ndarray]:
        est = self._estimator(
            C=self.C,
            max_iter=self.max_iter,
            tol=self.tol,
            random_state=sklearn_seed(self.random_state),
        ).fit(Z, y, sample_weight=sample_weight)
        return est, np.asarray(est.coef_, dtype=np.float64).T, est.intercept_


    def _regions(self, box: tuple[np.ndarray, np.ndarray], reduce: bool) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        """One piece per trained mode: ``s_i(x) >= s_j(x)`` for every other trained mode ``j``."""
        W, b = self.linear_scores()
        present = [int(k) for k in self.present_classes_]
        out: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in range(self.n_classes_)]
        for i in present:
            others = [j for j in present if j != i]
            H = np.vstack([(W[others] - W[i]).reshape(len(others), W.shape[1]), box[0]])
            h = np.concatenate([(b[i] - b[others]).reshape(len(others)), box[1]])
            piece = finish_piece(H, h, self.mean_, self.scale_, reduce)
            out[i] = [] if piece is None else [piece]
        return out


class LinearSVMClassifier(LinearClassifier):
    """Mode classifier by one-vs-rest linear support-vector machines.

    Parameters
    ----------
    n_classes : int, optional
        Total number of modes (may instead be given to :meth:`fit`).
    C : float, default 1.0
        Penalty of margin violations (on standardised regressors).
    max_iter : int, default 10000
        Maximum liblinear iterations.
    tol : float, default 1e-4
        Stopping tolerance.
    random_state : int, numpy Generator or None
        Seed of liblinear's coordinate order (dual solver).

    Notes
    -----
    With two trained modes the scores are ``(-f, f)`` for the single machine
    ``f``.  See :class:`pwaopt.classifiers.base.Classifier` for attributes.
    """

    kind = "linear-svm"
    _estimator = LinearSVC
    _binary_factor = 1.0

    def __init__(
        self,
        n_classes: int | None = None,
        *,
        C: float = DEFAULT_C,
        max_iter: int = DEFAULT_SVM_MAX_ITER,
        tol: float = 1e-4,
        random_state: Any = None,
    ) -> None:
        self.n_classes = n_classes
        self.C = C
        self.max_iter = max_iter
        self.tol = tol
        self.random_state = random_state


class LogisticClassifier(LinearClassifier):
    """Mode classifier by multinomial logistic regression.

    Parameters
    ----------
    n_classes : int, optional
        Total number of modes (may instead be given to :meth:`fit`).
    C : float, default 1.0
        Inverse L2 penalty (on standardised regressors).
    max_iter : int, default 1000
        Maximum lbfgs iterations.
    tol : float, default 1e-4
        Stopping tolerance.
    random_state : int, numpy Generator or None
        Kept for a uniform interface (lbfgs is deterministic).

    Notes
    -----
    With two trained modes scikit-learn fits one logit ``z``; the scores are
    ``(-z/2, z/2)``, the equivalent centred multinomial logits.
    """

    kind = "logistic"
    _estimator = LogisticRegression
    _binary_factor = 0.5
    _one_blas_thread = True

    def __init__(
        self,
        n_classes: int | None = None,
        *,
        C: float = DEFAULT_C,
        max_iter: int = DEFAULT_LOGISTIC_MAX_ITER,
        tol: float = 1e-4,
        random_state: Any = None,
    ) -> None:
        self.n_classes = n_classes
        self.C = C
        self.max_iter = max_iter
        self.tol = tol
        self.random_state = random_state
