"""The parameters of :class:`~pwaopt.pwarx.PWARX`: choices, defaults and their one check.

The defaults of pwaopt 0.2 (:data:`DEFAULT_CLASSIFIER`, ``regressor="standard"``,
``refinement="joint"``) were chosen for the free-run accuracy of the hard
model; the thesis's pipeline (pwaopt 0.1's defaults) is
``classifier="mlp", regressor="modified", refinement="none"``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pwaopt import classifiers as _classifiers
from pwaopt._validation import check_choice, check_int, check_limits
from pwaopt.classifiers.base import Classifier
from pwaopt.identification import get_method
from pwaopt.pwarx.joint import JOINT_LOSSES
from pwaopt.pwarx.layout import regressor_layout

__all__ = ["DEFAULT_CLASSIFIER", "REFINEMENTS", "REFINEMENT_KEYS", "check_pwarx_params"]

#: ``refinement`` choices: the thesis's two steps alone, or followed by :func:`~pwaopt.pwarx.joint.joint_identify`.
REFINEMENTS: tuple[str, ...] = ("none", "joint")
#: The default partition estimator (pwaopt 0.2; the thesis's, and pwaopt 0.1's, is ``"mlp"``).
DEFAULT_CLASSIFIER = "pairwise"
#: Keys of ``refinement_options``.
REFINEMENT_KEYS: tuple[str, ...] = ("loss", "max_iter", "tol", "patience", "cluster_gammas")


def check_pwarx_params(model: Any) -> None:
    """Check every parameter of a :class:`~pwaopt.pwarx.PWARX` (called by ``fit``, ``from_parts``, ``load``).

    Raises
    ------
    TypeError, ValueError
        Naming the parameter and what it must be.
    """
    check_int(model.n_models, "n_models", minimum=1)
    regressor_layout(model.na, model.nb, 1, model.regressor)
    if not isinstance(model.method, str):
        raise TypeError(f"method must be a method name (str), got {type(model.method).__name__}")
    get_method(model.method)  # ValueError listing the known names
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
    for name in ("method_options", "classifier_options"):
        opts = getattr(model, name)
        if opts is not None and not isinstance(opts, Mapping):
            raise TypeError(f"{name} must be a dict or None, got {type(opts).__name__}")
        if opts and "random_state" in opts:
            raise ValueError(
                f"{name} must not set random_state: PWARX(random_state=...) seeds both steps"
            )
    if model.method_options and "n_models" in model.method_options:
        raise ValueError("method_options must not set n_models: use PWARX(n_models=...)")
    if model.classifier_options and "n_classes" in model.classifier_options:
        raise ValueError("classifier_options must not set n_classes: it is n_models")
    check_limits(model.output_limits, "output_limits")
    check_choice(model.refinement, "refinement", REFINEMENTS)
    opts = model.refinement_options
    if opts is not None and not isinstance(opts, Mapping):
        raise TypeError(f"refinement_options must be a dict or None, got {type(opts).__name__}")
    unknown = sorted(set(opts or {}) - set(REFINEMENT_KEYS))
    if unknown:
        raise ValueError(f"refinement_options has unknown keys {unknown}; known: {list(REFINEMENT_KEYS)}")
    if opts and "loss" in opts:
        check_choice(opts["loss"], "refinement_options['loss']", JOINT_LOSSES)
    if opts and model.refinement == "none":
        raise ValueError("refinement_options need refinement='joint'")
    if model.stable_margin is not None:
        if model.refinement == "none":
            raise ValueError(
                "stable_margin needs refinement='joint' (the two steps alone do not constrain theta); "
                "or refine the model with pwaopt.pwarx.refine(..., stable_margin=...)"
            )
        from pwaopt.pwarx.stability import check_margin

        check_margin(model.stable_margin)
