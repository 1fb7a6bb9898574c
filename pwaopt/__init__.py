"""pwaopt: identification and control of switched and nonlinear systems with PWARX models.

Capability subpackages: ``pwaopt.identification`` (switched least squares,
online, multiple MLPs, baselines), ``pwaopt.classifiers`` (partitions),
``pwaopt.pwarx`` (PWARX models, their file, refinement, order selection),
``pwaopt.control`` (one-step-ahead control, closed loop, PID, transition-aware
control), ``pwaopt.transition`` (N^p transition models), ``pwaopt.analysis`` (Lyapunov
certificates; the ``analysis`` extra) and
``pwaopt.solvers`` (numerical back ends).  The plant catalogue
``pwaopt.models`` and the studies ``pwaopt.studies`` are imported on first
use, so that the core library never depends on them.

Every public name below is imported on first use (PEP 562), so that
``import pwaopt`` stays cheap (a CLI call pays only for what it uses):
``po.PWARX`` imports :mod:`pwaopt.pwarx` and scikit-learn at that moment.
"""

from __future__ import annotations

import importlib
from typing import Any

from pwaopt import _source_tree
from pwaopt._moved import install as _install_moved_paths

_source_tree.install(__path__[0])  # models/, solvers/, studies/ of an uninstalled checkout
_install_moved_paths()  # old module paths (pwaopt.smooth, ...) keep importing for one release

__version__ = "0.3.0"

#: module -> the public names it gives ``pwaopt``
_PUBLIC: dict[str, tuple[str, ...]] = {
    "pwaopt.control": (
        "PID", "ClosedLoopResult", "OneStepAhead", "OracleNMPC", "PredictiveControl",
        "TransitionControlResult", "TransitionController", "closed_loop", "simulate_transition_control",
        "tune_pid",
    ),
    "pwaopt.datasets": ("CascadedTanks", "load_cascaded_tanks"),
    "pwaopt.identification": (
        "LGM", "LHM", "MultipleMLP", "OnlineSwitchedLS", "SwitchedFit", "algebraic", "get_method", "lgm",
        "lhm", "method_names", "switched_cost",
    ),
    "pwaopt.metrics": ("delta_theta", "fit_percent", "match_models", "max_parameter_error", "rmse",
                       "sigma_eps2"),
    "pwaopt.plant": ("Plant",),
    "pwaopt.pwarx": (
        "PWARX", "OrderSelection", "RefineResult", "RegressorLayout", "SmoothPWARX", "load_model", "refine",
        "regressor_layout", "select_order", "simulation_cost",
    ),
    "pwaopt.regressors": ("add_constant", "arx_regressors"),
    "pwaopt.transition": (
        "NonlinearTransitionModel", "NpModelMatch", "NpModelSetup", "TransitionModel", "linearize_switched",
        "local_transition_models", "nonlinear_transition_models", "np_model_setup", "observability_matrix",
        "simulate_switched",
        "simulate_switched_nonlinear", "symbolic_observable_canonical", "transition_models",
        "verify_transition_models",
    ),
}
#: subpackages and modules reachable as attributes (``po.models``, ``po.signals``, ...)
_MODULES = ("analysis", "classifiers", "control", "exceptions", "identification", "models", "pwarx",
            "signals", "solvers", "studies", "transition")

_ORIGIN = {name: module for module, names in _PUBLIC.items() for name in names}

__all__ = sorted([*_ORIGIN, *_MODULES, "__version__"])


def __getattr__(name: str) -> Any:
    if name in _ORIGIN:
        value = getattr(importlib.import_module(_ORIGIN[name]), name)
    elif name in _MODULES:
        value = importlib.import_module(f"pwaopt.{name}")
    else:
        raise AttributeError(f"module 'pwaopt' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
