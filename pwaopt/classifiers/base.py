"""Abstract base class of the mode classifiers (step 2 of the identification).

A mode classifier learns the partition of the regressor space (thesis section
3.4): it is trained on regressors labelled by the model with the smallest
error and maps a regressor to the index of the active mode, ``sigma = h(x)``.
For control (Method IV, section 4.3.4) the classifier is also exported as a
CasADi graph of real-valued *scores*, one per mode, so that the constraint
"mode ``s`` is active" can be written ``score_s(x) - score_j(x) >= margin``
for every ``j != s``.

Every classifier here has the same structure::

    z = (x - mean) / scale                 standardisation, kept in the model
    scores(x) = phi(z) @ W + b             W: (n_phi, n_classes), b: (n_classes,)

where ``phi`` is the kind's feature map: the identity for the linear kinds,
the hidden layers of a multilayer perceptron, or the RBF kernel values
against the support vectors.  The scores are computed from these stored
numbers by pwaopt's own numpy forward pass (and the identical CasADi graph),
not by the scikit-learn object: after :meth:`Classifier.from_dict` there is
no scikit-learn object at all, so a saved classifier does not depend on
scikit-learn's private attributes or version.  ``predict`` is defined as
``argmax(scores)`` (first index on ties), so the two always agree.

Conventions on the scores
-------------------------
* Scores are *centred* over the modes that had training samples (they sum
  to zero across those modes).  This changes neither the argmax nor any
  difference ``score_s - score_j`` between two trained modes, and it makes
  ``max_j score_j(x) >= 0`` everywhere.
* A mode without training samples gets the constant score
  :data:`EMPTY_SCORE` (zero weights), so it is never predicted, and, for
  ``margin <= -EMPTY_SCORE``, the Method IV constraint set of a trained mode
  ``s`` is exactly the region where ``s`` is predicted.
* With exactly two trained modes, scikit-learn fits one decision function
  ``f``; the scores are ``(-f, f)`` for the one-vs-rest kinds (``"svm"``,
  ``"linear-svm"``) and ``(-f/2, f/2)`` for the softmax kinds (``"mlp"``,
  ``"logistic"``), i.e. the centred multinomial logits.
* With a single trained mode (all labels equal) the classifier is constant.

Threads
-------
``"mlp"`` and ``"logistic"``, which scikit-learn trains by L-BFGS on dense
products, train with the BLAS thread pool limited to one thread
(``_one_blas_thread``).  Their products are small, thousands of rows by a few
columns or 20 units.  When another process holds a core, the threads'
synchronisation can cost far more than they give.  How much depends on the
load, the size and the number of iterations.  On the shared 2-core machine,
with one other process running, an MLP of 20 tanh units trained by L-BFGS for
100 iterations took these times (2026-12-22):

========  ==========  ===============
rows      one thread  default threads
========  ==========  ===============
4000      0.27 s      0.26 s
40000     3.4 s       122 s
200000    16 s        302 s
========  ==========  ===============

NL1's MLP partition (T = 4000, N = 8, 2000 iterations) took 6.2 s against
98 s.  ``LogisticRegression`` ran 5 times faster, at 4000 rows and at 40000.
The floats then do not depend on the machine's thread count either.  The other
kinds are left alone: liblinear and libsvm (``"linear-svm"``, ``"svm"``) use no
BLAS, and the LP kinds were not measured to gain.
"""

from __future__ import annotations

import inspect
import numbers
from abc import ABC, abstractmethod
from collections.abc import Mapping
from contextlib import nullcontext
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from sklearn.base import BaseEstimator
from threadpoolctl import threadpool_limits

from pwaopt._validation import as_array, check_int, check_same_length
from pwaopt.classifiers._decode import decode_fitted
from pwaopt.classifiers._inputs import check_sample_weight, sklearn_seed
from pwaopt.classifiers._lp import box_rows
from pwaopt.exceptions import DataError, ModelFileError, NotFittedError
from pwaopt.limits import MAX_ABS_VALUE

__all__ = ["EMPTY_SCORE", "FORMAT_VERSION", "Classifier", "sklearn_seed"]

#: Constant score of a mode that had no training samples.  Trained modes
#: always have a maximum score >= 0, so an empty mode is never predicted.
EMPTY_SCORE: float = -1.0e3

#: Version of the dictionary layout written by :meth:`Classifier.to_dict`.
FORMAT_VERSION: int = 1

_COMMON_KEYS = (
    "kind",
    "format_version",
    "params",
    "n_classes",
    "n_features",
    "present_classes",
    "mean",
    "scale",
    "score_weights",
    "score_bias",
)


class Classifier(BaseEstimator, ABC):
    """Base class of the mode classifiers: scores, CasADi export, JSON form.

    Subclasses set the class attributes :attr:`kind` (registry name),
    :attr:`is_linear` and ``_binary_factor``, store their hyperparameters in
    ``__init__`` (scikit-learn style, nothing else) and implement the
    feature map ``phi`` in numpy and CasADi, the fit of the scikit-learn
    estimator and their part of the dictionary form.

    Attributes
    ----------
    n_classes_ : int
        Total number of modes (score columns), including modes without
        training samples.
    n_features_in_ : int
        Dimension of the regressor.
    present_classes_ : ndarray of int
        Modes that had training samples, increasing.
    mean_, scale_ : ndarray of shape (n_features_in_,)
        Standardisation: ``z = (x - mean_) / scale_``.  ``scale_`` is the
        population standard deviation of the training data, 1 for constant
        features.
    score_weights_ : ndarray of shape (n_phi, n_classes_)
        Weights of the final (linear) score layer on ``phi(z)``.
    score_bias_ : ndarray of shape (n_classes_,)
        Its bias.
    estimator_ : object or None
        The fitted scikit-learn estimator, kept for inspection; ``None`` for
        a constant (one-mode) classifier and after :meth:`from_dict`.  It is
        not used to compute scores.
    """

    #: Registry name, also the ``"kind"`` field of the dictionary form.
    kind: ClassVar[str] = ""
    #: Whether the scores are affine in x (polyhedral regions).
    is_linear: ClassVar[bool] = False
    #: Whether every region is a finite union of polyhedra given by :meth:`regions`
    #: (true for the linear kinds and for the LP-based kinds of
    #: :mod:`pwaopt.classifiers.polyhedral`, whose scores are piecewise affine).
    is_polyhedral: ClassVar[bool] = False
    #: Score scaling of the single decision function in the two-mode case.
    _binary_factor: ClassVar[float] = 1.0
    #: Whether :meth:`_fit_estimator` runs with the BLAS thread pool limited to one thread
    #: (module docstring, "Threads"): true for ``"mlp"`` and ``"logistic"``, trained by
    #: scikit-learn's L-BFGS on dense products.
    _one_blas_thread: ClassVar[bool] = False

    # ------------------------------------------------------------------ fit
    def fit(
        self,
        X: Any,
        labels: Any,
        n_classes: int | None = None,
        sample_weight: Any = None,
    ) -> Classifier:
        """Fit the classifier to labelled regressors, optionally cost-weighted.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features)
            Regressors, one per row.
        labels : array_like of int, shape (n_samples,)
            Mode of each regressor, in ``0 .. n_classes - 1``.
        n_classes : int, optional
            Total number of modes.  Required here unless given to the
            constructor (modes without samples cannot be inferred); if both
            are given they must agree.
        sample_weight : array_like of shape (n_samples,), optional
            Non-negative cost of misclassifying each sample (cost-sensitive
            fitting), e.g. :func:`pwaopt.classifiers.misclassification_costs`
            of the submodels' errors.  Only ratios matter: the weights are
            scaled to mean 1 over the samples kept, so ``C``/``alpha`` keep
            their meaning.  Samples of weight 0 are left out of the fit (a
            mode whose samples all weigh 0 counts as a mode without samples);
            the standardisation still uses every row of ``X``.  ``None``
            (default) weighs every sample equally, and so do equal weights
            (the fit is then exactly the unweighted one).

        Returns
        -------
        self

        Raises
        ------
        DataError
            If ``X`` or ``labels`` hold NaN/inf, have the wrong shape or
            different lengths, if ``X`` has no rows, or if a label is not an
            integer in range; if ``sample_weight`` has the wrong shape, NaN,
            a negative entry, or no positive entry.
        ValueError, TypeError
            If ``n_classes`` is missing, not a positive int or conflicts with
            the constructor's.

        Warns
        -----
        ConvergenceWarning
            Passed on from scikit-learn when its solver stops at ``max_iter``
            (increase ``max_iter`` or loosen the regularisation).  It is not
            silenced: a non-converged classifier is still usable but the user
            should know.
        """
        X = as_array(X, "X", ndim=2, min_rows=1, max_abs=MAX_ABS_VALUE)
        if X.shape[1] < 1:
            raise DataError(f"X must have at least one column, got shape {X.shape}")
        y = as_array(labels, "labels", ndim=1)
        check_same_length(X=X, labels=y)
        n_classes = self._resolve_n_classes(n_classes)
        if not np.all(y == np.round(y)):
            raise DataError("labels must be integers (mode indices)")
        if y.min() < 0 or y.max() >= n_classes:
            raise DataError(
                f"labels must lie in 0..{n_classes - 1} (n_classes={n_classes}), "
                f"got values in {int(y.min())}..{int(y.max())}"
            )
        y = y.astype(np.int64)
        weight = check_sample_weight(sample_weight, y.shape[0])
        self._check_hyperparameters()

        mean = X.mean(axis=0)
        std = X.std(axis=0)
        # relative to the feature's own size: a feature of tiny units still varies (std 1e-16 is no constant)
        constant = std <= 10.0 * np.finfo(np.float64).eps * np.abs(mean)
        scale = np.where(constant, 1.0, std)
        Z = (X - mean) / scale
        if weight is not None:
            keep = weight > 0
            Z, y, weight = Z[keep], y[keep], weight[keep]
            with np.errstate(over="ignore"):
                w_mean = weight.mean()
            if not np.isfinite(w_mean):  # weights near 1e308: their sum overflows
                weight = weight / weight.max()
                w_mean = weight.mean()
            weight = weight / w_mean
            if np.all(weight == weight[0]):
                weight = None  # equal weights: exactly the unweighted fit
        present = np.unique(y)

        if present.size == 1:
            estimator = None
            n_phi = self._fit_constant(Z)
            weights = np.zeros((n_phi, 1))
            bias = np.zeros(1)
        else:
            with threadpool_limits(limits=1) if self._one_blas_thread else nullcontext():
                estimator, raw_w, raw_b = self._fit_estimator(Z, y, present, weight)
            weights, bias = self._present_scores(raw_w, raw_b, present.size)

        full_w = np.zeros((weights.shape[0], n_classes))
        full_b = np.full(n_classes, EMPTY_SCORE)
        full_w[:, present] = weights
        full_b[present] = bias

        return self._set_fitted(n_classes, present, mean, scale, full_w, full_b, estimator)

    def _set_fitted(
        self,
        n_classes: int,
        present: np.ndarray,
        mean: np.ndarray,
        scale: np.ndarray,
        weights: np.ndarray,
        bias: np.ndarray,
        estimator: Any,
    ) -> Classifier:
        """Store the learned attributes common to every kind (by :meth:`fit` and :meth:`from_dict`)."""
        self.n_classes_ = n_classes
        self.n_features_in_ = mean.shape[0]
        self.present_classes_ = present
        self.mean_ = mean
        self.scale_ = scale
        self.score_weights_ = weights
        self.score_bias_ = bias
        self.estimator_ = estimator
        return self

    def _resolve_n_classes(self, n_classes: int | None) -> int:
        own = getattr(self, "n_classes", None)
        if n_classes is None and own is None:
            raise ValueError(
                "n_classes (the total number of modes) must be given to the constructor "
                "or to fit; it cannot be inferred because modes may have no samples"
            )
        if own is not None:
            own = check_int(own, "n_classes", minimum=1)
        if n_classes is None:
            return own
        n_classes = check_int(n_classes, "n_classes", minimum=1)
        if own is not None and n_classes != own:
            raise ValueError(
                f"fit got n_classes={n_classes} but the classifier was built with "
                f"n_classes={own}"
            )
        return n_classes

    def _present_scores(
        self, raw_w: np.ndarray, raw_b: np.ndarray, n_present: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Turn the estimator's decision functions into centred scores."""
        raw_w = np.asarray(raw_w, dtype=np.float64)
        raw_b = np.asarray(raw_b, dtype=np.float64).ravel()
        if raw_w.shape[1] == 1 and n_present == 2:
            f = self._binary_factor
            return np.hstack([-f * raw_w, f * raw_w]), np.array([-f * raw_b[0], f * raw_b[0]])
        return raw_w - raw_w.mean(axis=1, keepdims=True), raw_b - raw_b.mean()

    # ------------------------------------------------------- subclass hooks
    def _check_hyperparameters(self) -> None:
        """Check hyperparameters that pwaopt itself relies on (default: none)."""

    @abstractmethod
    def _fit_estimator(
        self,
        Z: np.ndarray,
        y: np.ndarray,
        present: np.ndarray,
        sample_weight: np.ndarray | None = None,
    ) -> tuple[Any, np.ndarray, np.ndarray]:
        """Fit on standardised ``Z`` with >= 2 modes present.

        ``sample_weight`` is ``None`` (equal weights) or positive with mean 1.
        Sets the kind's feature-map attributes and returns the estimator and
        the raw final layer ``(W, b)``: one column per present mode, or a
        single column with two present modes.
        """

    @abstractmethod
    def _fit_constant(self, Z: np.ndarray) -> int:
        """Set feature-map attributes for a one-mode fit; return ``n_phi``."""

    @abstractmethod
    def _features(self, Z: np.ndarray) -> np.ndarray:
        """Feature map ``phi`` on standardised rows, shape (n, n_phi)."""

    @abstractmethod
    def _features_casadi(self, z: Any) -> Any:
        """Feature map ``phi`` of a standardised CasADi column, (n_phi, 1)."""

    @abstractmethod
    def _kind_to_dict(self) -> dict[str, Any]:
        """The kind's own entries of the dictionary form (JSON-able)."""

    @abstractmethod
    def _kind_from_dict(self, d: Mapping[str, Any], n_features: int) -> int:
        """Validate and set the kind's own entries; return ``n_phi``."""

    def _params_to_json(self) -> dict[str, Any]:
        """Hyperparameters as JSON-able values."""
        params = self.get_params(deep=False)
        rs = params.get("random_state")
        if rs is not None and not (
            isinstance(rs, numbers.Integral) and not isinstance(rs, bool)
        ):
            params["random_state"] = None  # a generator object has no JSON form
        elif rs is not None:
            params["random_state"] = int(rs)
        for key, value in params.items():  # numpy scalars (n_classes = labels.max() + 1) as plain numbers
            if isinstance(value, np.generic):
                params[key] = value.item()
        return params

    @classmethod
    def _params_from_json(cls, params: Mapping[str, Any]) -> dict[str, Any]:
        """Hyperparameters from their JSON form (default: unchanged)."""
        return dict(params)

    # -------------------------------------------------------------- scoring
    def _check_fitted(self) -> None:
        if not hasattr(self, "score_weights_"):
            raise NotFittedError(
                f"this {type(self).__name__} is not fitted yet: call "
                "fit(X, labels, n_classes) or build it with from_dict"
            )

    def scores(self, X: Any) -> np.ndarray:
        """Real-valued score of every mode.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)
            Regressors, one per row.

        Returns
        -------
        ndarray of shape (n_samples, n_classes_)
            Scores; ``predict(X) == argmax(scores(X), axis=1)``.
        """
        Z = self._standardised(X)
        return self._features(Z) @ self.score_weights_ + self.score_bias_

    def _standardised(self, X: Any) -> np.ndarray:
        """``X`` checked (fitted classifier, 2-D, ``n_features_in_`` columns) and standardised, ``(X - mean_) / scale_``."""
        self._check_fitted()
        X = as_array(X, "X", ndim=2)
        if X.shape[1] != self.n_features_in_:
            raise DataError(
                f"X must have {self.n_features_in_} columns (n_features_in_), got shape {X.shape}"
            )
        return (X - self.mean_) / self.scale_

    def predict(self, X: Any) -> np.ndarray:
        """Mode of each regressor: the index of its largest score.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)

        Returns
        -------
        ndarray of int64, shape (n_samples,)
        """
        return np.argmax(self.scores(X), axis=1).astype(np.int64)

    def to_casadi(self, x: Any) -> Any:
        """CasADi expression of the score vector at ``x``.

        Parameters
        ----------
        x : casadi.SX, casadi.MX or casadi.DM
            The regressor, a column ``(n_features_in_, 1)`` (a row is
            accepted and transposed).

        Returns
        -------
        casadi.SX, casadi.MX or casadi.DM
            Column ``(n_classes_, 1)`` of scores, of the same type as ``x``.
        """
        self._check_fitted()
        if not isinstance(x, (ca.SX, ca.MX, ca.DM)):
            raise TypeError(f"x must be a casadi SX, MX or DM, got {type(x).__name__}")
        n = self.n_features_in_
        if x.shape == (1, n) and n != 1:
            x = x.T
        if x.shape != (n, 1):
            raise DataError(f"x must have shape ({n}, 1), got {x.shape}")
        z = (x - ca.DM(self.mean_)) / ca.DM(self.scale_)
        bias = ca.DM(self.score_bias_)
        if self.score_weights_.shape[0] == 0:
            return type(x)(bias)
        phi = self._features_casadi(z)
        return ca.mtimes(ca.DM(self.score_weights_.T), phi) + bias

    def casadi_function(self, symbol: str = "SX") -> ca.Function:
        """The scores as ``casadi.Function('scores', [x], [s])``.

        Parameters
        ----------
        symbol : {"SX", "MX"}, default "SX"
            Symbol type of the graph.  SX evaluates fastest; MX keeps large
            kernel expansions compact.

        Returns
        -------
        casadi.Function
            Input ``x`` of shape (n_features_in_, 1), output ``s`` of shape
            (n_classes_, 1).
        """
        self._check_fitted()
        if symbol not in ("SX", "MX"):
            raise ValueError(f"symbol must be 'SX' or 'MX', got {symbol!r}")
        sym = ca.SX if symbol == "SX" else ca.MX
        x = sym.sym("x", self.n_features_in_)
        return ca.Function("scores", [x], [self.to_casadi(x)], ["x"], ["s"])

    def linear_scores(self) -> tuple[np.ndarray, np.ndarray]:
        """Affine scores in the original (unscaled) coordinates.

        Returns
        -------
        W : ndarray of shape (n_classes_, n_features_in_)
        b : ndarray of shape (n_classes_,)
            ``scores(X) == X @ W.T + b`` (up to rounding); the region of mode
            ``s`` is the polyhedron ``(W[s] - W[j]) x + b[s] - b[j] >= 0``.

        Raises
        ------
        TypeError
            If the classifier is not linear (``is_linear`` is False).
        """
        if not self.is_linear:
            raise TypeError(f"linear_scores needs a linear classifier; {self.kind!r} is not linear")
        self._check_fitted()
        weights = self.score_weights_
        W = (weights / self.scale_[:, None]).T
        b = self.score_bias_ - (self.mean_ / self.scale_) @ weights
        return W, b

    def regions(
        self, *, bounds: Any = None, reduce: bool = True
    ) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        """The partition as unions of polyhedra, in the original coordinates.

        Parameters
        ----------
        bounds : (lo, hi), optional
            A box ``lo <= x <= hi`` (arrays of shape (n_features_in_,), or
            scalars) intersected with every piece, e.g. the range of the
            data for a MILP's big-M constants; ``None`` (default) is the
            whole space.
        reduce : bool, default True
            Remove redundant rows (one small HiGHS LP per row) and pieces
            without interior.  ``False`` returns the rows as constructed.

        Returns
        -------
        list of length n_classes_ of lists of (H, h)
            ``regions()[i]`` lists the pieces of mode ``i``: ``x`` lies in
            the region of mode ``i`` iff ``H @ x <= h`` for one of its pieces
            ``(H, h)`` (``H`` of shape (m, n_features_in_), ``h`` of shape
            (m,); ``m = 0`` is the whole space).  A mode without training
            samples has no pieces (it is never predicted).  The pieces are
            closed: on a common boundary (a tie of the scores, a set of
            measure zero) ``predict`` returns the first mode, while ``x`` lies
            in the pieces of every mode that ties.

        Notes
        -----
        For the affine kinds (``is_linear``: scores ``s(x) = W x + b`` from
        :meth:`linear_scores`) mode ``i`` has one piece: ``s_i(x) >= s_j(x)``
        for every other trained mode ``j``, i.e. the rows
        ``(W_j - W_i) x <= b_i - b_j``.  Modes without samples contribute no
        rows: their constant score :data:`EMPTY_SCORE` is below the largest
        score everywhere.  Rows of non-adjacent modes are redundant but kept
        (removing them needs one LP per row).  Kinds with piecewise-affine
        scores give their own pieces (``_regions``).

        Raises
        ------
        TypeError
            If the regions are not polyhedra (``is_polyhedral`` is False,
            e.g. ``"mlp"``, ``"svm"``); the message names the polyhedral kinds.
        NotFittedError
            Before :meth:`fit`.
        """
        if not self.is_polyhedral:
            from pwaopt.classifiers import polyhedral_names

            poly = polyhedral_names()
            raise TypeError(
                f"regions() needs a polyhedral classifier; the regions of a {self.kind!r} "
                f"classifier are not polyhedra. Use one of {', '.join(map(repr, poly))}"
            )
        self._check_fitted()
        return self._regions(box_rows(bounds, self.n_features_in_), reduce)

    def _regions(self, box: tuple[np.ndarray, np.ndarray], reduce: bool) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        """:meth:`regions` of a fitted polyhedral kind, each piece intersected with ``box`` rows."""
        raise NotImplementedError(f"{type(self).__name__} must implement _regions()")  # pragma: no cover

    # -------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able description of the fitted classifier.

        Returns
        -------
        dict
            Only ``str``, ``int``, ``float``, ``None``, lists and dicts; with
            ``"kind"`` and ``"format_version"``.  :meth:`from_dict` rebuilds a
            classifier with identical scores (floats survive ``json``
            exactly).  The hyperparameters are stored under ``"params"``; a
            ``random_state`` generator object is stored as ``None``.
        """
        self._check_fitted()
        d: dict[str, Any] = {
            "kind": self.kind,
            "format_version": FORMAT_VERSION,
            "params": self._params_to_json(),
            "n_classes": int(self.n_classes_),
            "n_features": int(self.n_features_in_),
            "present_classes": [int(k) for k in self.present_classes_],
            "mean": self.mean_.tolist(),
            "scale": self.scale_.tolist(),
            "score_weights": self.score_weights_.tolist(),
            "score_bias": self.score_bias_.tolist(),
        }
        d.update(self._kind_to_dict())
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Classifier:
        """Rebuild a fitted classifier from :meth:`to_dict` output, without refitting.

        Called on :class:`Classifier` itself, dispatches on ``d["kind"]``.

        Raises
        ------
        ModelFileError
            If ``d`` is not a mapping, lacks an entry, has an unknown kind or
            format version, wrong shapes, non-finite numbers or inconsistent
            content.
        """
        if not isinstance(d, Mapping):
            raise ModelFileError(f"a classifier dict must be a mapping, got {type(d).__name__}")
        if not cls.kind:
            from pwaopt.classifiers import from_dict as dispatch

            return dispatch(d)
        missing = [k for k in _COMMON_KEYS if k not in d]
        if missing:
            raise ModelFileError(f"classifier dict lacks entries {missing}")
        if d["kind"] != cls.kind:
            raise ModelFileError(f"classifier dict has kind {d['kind']!r}, expected {cls.kind!r}")
        version = d["format_version"]
        if isinstance(version, bool) or version != FORMAT_VERSION:
            raise ModelFileError(
                f"unsupported classifier format_version {version!r}; this pwaopt reads "
                f"{FORMAT_VERSION}"
            )
        params = d["params"]
        if not isinstance(params, Mapping):
            raise ModelFileError("'params' must be a mapping of hyperparameters")
        known = set(inspect.signature(cls.__init__).parameters) - {"self"}
        unknown = sorted(set(params) - known)
        if unknown:
            raise ModelFileError(f"unknown {cls.kind!r} hyperparameters {unknown}")
        try:
            obj = cls(**cls._params_from_json(params))
            obj._check_hyperparameters()  # pwaopt's checks of the settings a refit would use
        except (TypeError, ValueError) as exc:
            raise ModelFileError(f"invalid {cls.kind!r} hyperparameters: {exc}") from None

        n_classes, present, mean, scale, weights, bias = decode_fitted(
            d, lambda n_features: obj._kind_from_dict(d, n_features)
        )
        return obj._set_fitted(n_classes, present, mean, scale, weights, bias, None)
