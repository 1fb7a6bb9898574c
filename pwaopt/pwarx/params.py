"""The parameters of :class:`~pwaopt.pwarx.PWARX`: choices, defaults, their constraints and their one check.

The defaults since pwaopt 0.2 (:data:`DEFAULT_CLASSIFIER`, ``regressor="standard"``,
``refinement="joint"``) were chosen for the free-run accuracy of the hard
model; the thesis's pipeline (pwaopt 0.1's defaults) is
``classifier="mlp", regressor="modified", refinement="none"``.

The constraints are declared once, as :class:`~pwaopt.identification.Constraint`
tables: :data:`PARAMS` (the model's own scalars), :data:`REFINEMENT_OPTIONS`
(the joint refinement's options) and, for the first-step methods,
:data:`pwaopt.identification.METHOD_OPTIONS` (applied by
:func:`~pwaopt.identification.as_method`, as for method objects).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sklearn.base import clone

from pwaopt import classifiers as _classifiers
from pwaopt._validation import check_limits, check_seed
from pwaopt.classifiers.base import Classifier
from pwaopt.identification.methods import Constraint, as_method, check_params
from pwaopt.pwarx.joint import JOINT_OPTIONS
from pwaopt.pwarx.layout import regressor_layout

__all__ = ["DEFAULT_CLASSIFIER", "PARAMS", "REFINEMENTS", "REFINEMENT_KEYS", "REFINEMENT_OPTIONS",
           "check_pwarx_params", "make_classifier"]

#: ``refinement`` choices: the thesis's two steps alone, with the cost-sensitive region fit
#: (:func:`~pwaopt.classifiers.cost_sensitive_labels`), or followed by :func:`~pwaopt.pwarx.joint.joint_identify`.
REFINEMENTS: tuple[str, ...] = ("none", "cost-sensitive", "joint")
#: The default partition estimator (pwaopt 0.3; pwaopt 0.2's was ``"pairwise"``, the thesis's and pwaopt 0.1's
#: ``"mlp"``): pairwise LPs, or
#: several polyhedra per mode where a held-out quarter of the samples shows a non-convex mode
#: (:class:`~pwaopt.classifiers.selected.SelectedPairwiseClassifier`; measured in the ``pwa-regions`` study).
DEFAULT_CLASSIFIER = "pairwise-select"
#: Scalar parameters of PWARX (the orders and ``regressor`` are the layout's, :func:`regressor_layout`).
PARAMS: dict[str, Constraint] = {
    "n_models": Constraint("int", minimum=1),
    "refinement": Constraint("choice", choices=REFINEMENTS),
}
#: Options of the joint refinement and what they must be: the table of :func:`~pwaopt.pwarx.joint.joint_identify`.
REFINEMENT_OPTIONS: dict[str, Constraint] = JOINT_OPTIONS
#: Keys of ``refinement_options``.
REFINEMENT_KEYS: tuple[str, ...] = tuple(REFINEMENT_OPTIONS)


def _check_options(opts: Any, name: str) -> None:
    if opts is not None and not isinstance(opts, Mapping):
        raise TypeError(f"{name} must be a dict or None, got {type(opts).__name__}")


def make_classifier(classifier: str | Classifier, options: Mapping[str, Any] | None, seed: Any) -> Classifier:
    """The unfitted classifier of a PWARX's ``classifier`` and ``classifier_options``.

    A kind name is built with ``options`` and ``random_state=seed``; an
    object is cloned, given ``options``, and seeded with ``seed`` only when
    it has no seed of its own.
    """
    opts = dict(options or {})
    if isinstance(classifier, Classifier):
        clf = clone(classifier)
        if opts:
            clf.set_params(**opts)
        if "random_state" in clf.get_params(deep=False) and clf.get_params()["random_state"] is None:
            clf.set_params(random_state=seed)
        return clf
    return _classifiers.get(classifier, random_state=seed, **opts)


def _check_classifier_settings(classifier: str | Classifier, options: Mapping[str, Any] | None) -> None:
    """The classifier the fit would build (:func:`make_classifier`) and pwaopt's checks of its settings.

    An unknown option or a bad value is refused here, when the model is
    built or loaded, not at the fit's classifier step.
    """
    try:
        clf = make_classifier(classifier, options, None)
    except (TypeError, ValueError) as exc:
        kind = classifier.kind if isinstance(classifier, Classifier) else classifier
        error = TypeError if isinstance(exc, TypeError) else ValueError
        raise error(f"classifier_options {sorted(options or {})} are not all settings of the {kind!r} "
                    f"classifier: {exc}") from None
    clf._check_hyperparameters()


def check_pwarx_params(model: Any) -> None:
    """Check every parameter of a :class:`~pwaopt.pwarx.PWARX` (called by ``fit``, ``from_parts``, ``load``).

    Raises
    ------
    TypeError, ValueError
        Naming the parameter and what it must be.
    """
    for name, constraint in PARAMS.items():
        constraint.check(getattr(model, name), name)
    regressor_layout(model.na, model.nb, 1, model.regressor)
    as_method(model.method, model.method_options)  # name, options and their constraints
    if isinstance(model.classifier, str):
        if model.classifier not in _classifiers.names():
            raise ValueError(
                f"classifier must be one of {', '.join(map(repr, _classifiers.names()))} "
                f"or a Classifier, got {model.classifier!r}"
            )
    elif not isinstance(model.classifier, Classifier):
        raise TypeError(
            f"classifier must be a name or a Classifier, got {type(model.classifier).__name__}"
        )
    _check_options(model.classifier_options, "classifier_options")
    if model.classifier_options and "random_state" in model.classifier_options:
        raise ValueError(
            "classifier_options must not set random_state: PWARX(random_state=...) seeds both steps"
        )
    if model.classifier_options and "n_classes" in model.classifier_options:
        raise ValueError("classifier_options must not set n_classes: it is n_models")
    _check_classifier_settings(model.classifier, model.classifier_options)
    check_seed(model.random_state)
    check_limits(model.output_limits, "output_limits")
    opts = model.refinement_options
    _check_options(opts, "refinement_options")
    unknown = sorted(set(opts or {}) - set(REFINEMENT_KEYS))
    if unknown:
        raise ValueError(f"refinement_options has unknown keys {unknown}; known: {list(REFINEMENT_KEYS)}")
    check_params(opts or {}, REFINEMENT_OPTIONS, "refinement_options")
    if opts and model.refinement != "joint":
        raise ValueError("refinement_options need refinement='joint'")
    if model.stable_margin is not None:
        if model.refinement != "joint":
            raise ValueError(
                "stable_margin needs refinement='joint' (the two steps alone do not constrain theta); "
                "or refine the model with pwaopt.pwarx.refine(..., stable_margin=...)"
            )
        from pwaopt.pwarx.stability import check_margin

        check_margin(model.stable_margin)
