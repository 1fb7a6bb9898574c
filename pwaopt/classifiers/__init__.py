"""Pluggable mode classifiers: the partition of the regressor space (step 2).

Thesis section 3.4 labels every training regressor by the model with the
smallest error and trains a classifier ``sigma = h(x)``; Method IV (section
4.3.4) uses it as a constraint ``score_s(x) - score_j(x) >= margin``.  Every
classifier here follows :class:`Classifier`: ``fit(X, labels, n_classes)``,
``predict``, ``scores`` (``predict == argmax(scores)``), ``to_casadi`` /
``casadi_function`` (the same scores as a CasADi graph), ``is_linear`` and
``linear_scores`` for the polyhedral kinds, and ``to_dict`` / ``from_dict``
(plain JSON, no pickle).

=====================  =========================================================  ====================
name                   estimator                                                  regions
=====================  =========================================================  ====================
``"mlp"``              multilayer perceptron, tanh, logits                        nonlinear
``"svm"``              one-vs-rest RBF support-vector machines                    nonlinear
``"linear-svm"``       one-vs-rest linear SVMs (``LinearSVC``)                    polyhedral, convex
``"logistic"``         multinomial logistic regression                            polyhedral, convex
``"rlp"``              multicategory robust LP (Bennett-Mangasarian 1994), HiGHS  polyhedral, convex
``"pairwise"``         one-vs-one robust LPs, one piece per mode                  polyhedral, convex
``"polyhedral"``       one-vs-one robust LPs between convex pieces of the modes   unions of polyhedra
``"pairwise-select"``  ``"pairwise"``, or ``"polyhedral"`` pieces where held-out  either (the default)
                       samples show a non-convex mode
=====================  =========================================================  ====================

Every kind takes ``fit(X, labels, n_classes, sample_weight=None)``: the
weight of a sample is what misclassifying it costs
(:func:`misclassification_costs`; :func:`misclassification_weights` gives the
saturated form to use as weights); :func:`clean_labels` relabels ambiguous
samples by their neighbours, and :func:`cost_sensitive_labels` gives both
labels and weights.  Polyhedral kinds (``is_polyhedral``) give the
partition as polyhedra through ``regions()``.

Examples
--------
>>> from pwaopt import classifiers
>>> clf = classifiers.get("logistic", random_state=0).fit(X, labels, n_classes=4)
>>> f = clf.casadi_function()            # casadi.Function('scores', [x], [s])
>>> clf2 = classifiers.from_dict(json.loads(json.dumps(clf.to_dict())))
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pwaopt._registry import Registry
from pwaopt.classifiers.base import EMPTY_SCORE, FORMAT_VERSION, Classifier
from pwaopt.classifiers.costs import (
    clean_labels,
    cost_sensitive_labels,
    misclassification_costs,
    misclassification_weights,
)
from pwaopt.classifiers.linear import LinearSVMClassifier, LogisticClassifier
from pwaopt.classifiers.mlp import MLPClassifier
from pwaopt.classifiers.polyhedral import (
    PairwiseClassifier,
    PolyhedralClassifier,
    RLPClassifier,
)
from pwaopt.classifiers.selected import SelectedPairwiseClassifier
from pwaopt.classifiers.svm import SVMClassifier
from pwaopt.exceptions import ModelFileError

__all__ = [
    "EMPTY_SCORE",
    "FORMAT_VERSION",
    "Classifier",
    "LinearSVMClassifier",
    "LogisticClassifier",
    "MLPClassifier",
    "PairwiseClassifier",
    "PolyhedralClassifier",
    "RLPClassifier",
    "SVMClassifier",
    "SelectedPairwiseClassifier",
    "clean_labels",
    "cost_sensitive_labels",
    "from_dict",
    "get",
    "misclassification_costs",
    "misclassification_weights",
    "names",
    "polyhedral_names",
    "register",
]

_REGISTRY: Registry[type[Classifier]] = Registry("classifier")


def register(cls: type[Classifier]) -> type[Classifier]:
    """Register a :class:`Classifier` subclass under its ``kind`` (usable as a decorator).

    Raises
    ------
    TypeError
        If ``cls`` is not a concrete :class:`Classifier` subclass with a ``kind``.
    ValueError
        If another class is already registered under that name.
    """
    if not (isinstance(cls, type) and issubclass(cls, Classifier)) or not cls.kind:
        raise TypeError(f"register needs a Classifier subclass with a 'kind', got {cls!r}")
    return _REGISTRY.add(cls.kind, cls)


for _cls in (
    MLPClassifier,
    SVMClassifier,
    LinearSVMClassifier,
    LogisticClassifier,
    RLPClassifier,
    PairwiseClassifier,
    PolyhedralClassifier,
    SelectedPairwiseClassifier,
):
    register(_cls)


def names() -> tuple[str, ...]:
    """Names of the registered classifiers, sorted."""
    return tuple(_REGISTRY.names())


def polyhedral_names() -> tuple[str, ...]:
    """Names of the registered kinds whose regions are polyhedra (``regions()`` works), sorted."""
    return tuple(k for k in names() if _REGISTRY.get(k).is_polyhedral)


def get(name: str, **params: Any) -> Classifier:
    """A new, unfitted classifier of kind ``name``.

    Parameters
    ----------
    name : str
        One of :func:`names`.
    **params
        Hyperparameters of that kind (e.g. ``n_classes``, ``random_state``).

    Raises
    ------
    ValueError
        If ``name`` is not registered.
    TypeError
        If a parameter is unknown to that kind.
    """
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ValueError(f"classifier must be one of {', '.join(map(repr, names()))}, got {name!r}")
    return _REGISTRY.get(name)(**params)


def from_dict(d: Mapping[str, Any]) -> Classifier:
    """Rebuild a fitted classifier of any registered kind from ``Classifier.to_dict`` output.

    Raises
    ------
    ModelFileError
        If ``d`` is malformed, of an unknown kind or version, or inconsistent.
    """
    if not isinstance(d, Mapping):
        raise ModelFileError(f"a classifier dict must be a mapping, got {type(d).__name__}")
    kind = d.get("kind")
    if not isinstance(kind, str) or kind not in _REGISTRY:
        raise ModelFileError(
            f"unknown classifier kind {kind!r}; known kinds are {', '.join(names())}"
        )
    return _REGISTRY.get(kind).from_dict(d)
