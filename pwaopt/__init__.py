"""pwaopt: identification and control of switched and nonlinear systems with PWARX models.

Capability subpackages: ``pwaopt.identification`` (switched least squares,
online, multiple MLPs, baselines), ``pwaopt.classifiers`` (partitions),
``pwaopt.pwarx`` (PWARX models, their file, refinement, order selection),
``pwaopt.control`` (one-step-ahead control, closed loop, PID, transition-aware
control), ``pwaopt.transition`` (N^p transition models) and
``pwaopt.solvers`` (numerical back ends).  The plant catalogue
``pwaopt.models`` and the studies ``pwaopt.studies`` are imported on first
use (``po.models``), so that the core library never depends on them.
"""

from __future__ import annotations

import importlib
from typing import Any

from pwaopt import exceptions, signals
from pwaopt._moved import install as _install_moved_paths
from pwaopt.control import (
    PID,
    ClosedLoopResult,
    NpModelMatch,
    NpModelSetup,
    OneStepAhead,
    TransitionControlResult,
    TransitionController,
    closed_loop,
    np_model_setup,
    simulate_transition_control,
    tune_pid,
)
from pwaopt.datasets import CascadedTanks, load_cascaded_tanks
from pwaopt.identification import (
    MultipleMLP,
    OnlineSwitchedLS,
    SwitchedFit,
    algebraic,
    get_method,
    lgm,
    lhm,
    method_names,
    switched_cost,
)
from pwaopt.metrics import delta_theta, fit_percent, match_models, max_parameter_error, rmse, sigma_eps2
from pwaopt.plant import Plant
from pwaopt.pwarx import (
    PWARX,
    OrderSelection,
    RefineResult,
    RegressorLayout,
    SmoothPWARX,
    refine,
    regressor_layout,
    select_order,
    simulation_cost,
)
from pwaopt.regressors import add_constant, arx_regressors
from pwaopt.transition import (
    NonlinearTransitionModel,
    TransitionModel,
    linearize_switched,
    local_transition_models,
    nonlinear_transition_models,
    observability_matrix,
    simulate_switched,
    simulate_switched_nonlinear,
    symbolic_observable_canonical,
    transition_models,
    verify_transition_models,
)

_install_moved_paths()  # old module paths (pwaopt.smooth, ...) keep importing for one release

__version__ = "0.1.0"

__all__ = [
    "CascadedTanks",
    "ClosedLoopResult",
    "MultipleMLP",
    "NonlinearTransitionModel",
    "NpModelMatch",
    "NpModelSetup",
    "OneStepAhead",
    "OnlineSwitchedLS",
    "OrderSelection",
    "PID",
    "PWARX",
    "RefineResult",
    "RegressorLayout",
    "SmoothPWARX",
    "Plant",
    "SwitchedFit",
    "TransitionControlResult",
    "TransitionController",
    "TransitionModel",
    "__version__",
    "add_constant",
    "algebraic",
    "arx_regressors",
    "closed_loop",
    "delta_theta",
    "exceptions",
    "fit_percent",
    "get_method",
    "lgm",
    "lhm",
    "load_cascaded_tanks",
    "linearize_switched",
    "local_transition_models",
    "match_models",
    "max_parameter_error",
    "method_names",
    "nonlinear_transition_models",
    "np_model_setup",
    "refine",
    "regressor_layout",
    "observability_matrix",
    "rmse",
    "select_order",
    "sigma_eps2",
    "signals",
    "simulate_switched",
    "simulate_switched_nonlinear",
    "simulate_transition_control",
    "simulation_cost",
    "switched_cost",
    "symbolic_observable_canonical",
    "transition_models",
    "tune_pid",
    "verify_transition_models",
]

_LAZY_SUBPACKAGES = ("models", "studies")


def __getattr__(name: str) -> Any:
    if name in _LAZY_SUBPACKAGES:
        return importlib.import_module(f"pwaopt.{name}")
    raise AttributeError(f"module 'pwaopt' has no attribute {name!r}")
