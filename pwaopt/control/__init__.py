"""Control of PWARX models (thesis Chapter 4): one-step-ahead laws, Methods I-V, PID baseline.

* :mod:`pwaopt.control.laws`: the laws (4.9), (4.10) and the cost (4.11).
* :class:`OneStepAhead`: the switched controller with Methods I-V of
  section 4.3 (Method IV with the ``exact``, ``ipopt`` and ``qp`` solvers).
* :class:`PID` and :func:`tune_pid`: the baseline of Table 4.1.
* :class:`PredictiveControl`: receding-horizon control over the PWARX model
  (:mod:`~.predictive`; exact big-M MILP/MIQP in :mod:`~.mixed_integer`,
  mode-sequence enumeration in :mod:`~.enumeration`, multiple-shooting NLPs in
  :mod:`~.shooting`), and :class:`OracleNMPC`, the same problem on the true plant.
* :func:`closed_loop`: a plant and a controller in closed loop (:mod:`~.closed_loop`).
* :func:`check_model`, :func:`as_box`: the checks every controller and :mod:`pwaopt.analysis` apply (:mod:`~.checks`).
* :mod:`~.transition_control`: control with N^p transition models (section 5.4).
"""

from pwaopt.control.checks import as_box, check_model
from pwaopt.control.closed_loop import ClosedLoopResult, closed_loop
from pwaopt.control.controller import (
    DEFAULT_MARGIN,
    FALLBACKS,
    METHODS,
    SOLVERS,
    OneStepAhead,
    StepInfo,
)
from pwaopt.control.laws import (
    one_step_ahead,
    one_step_cost,
    split_theta,
    weighted_one_step_ahead,
)
from pwaopt.control.pid import PID, tune_pid
from pwaopt.control.predictive import (
    COSTS,
    PREDICTIVE_FALLBACKS,
    PREDICTIVE_SOLVERS,
    PredictiveControl,
    PredictiveStep,
)
from pwaopt.control.shooting import OracleNMPC
from pwaopt.control.transition_control import (
    TransitionControlResult,
    TransitionController,
    simulate_transition_control,
)

__all__ = [
    "COSTS",
    "OracleNMPC",
    "PREDICTIVE_FALLBACKS",
    "PREDICTIVE_SOLVERS",
    "PredictiveControl",
    "PredictiveStep",
    "ClosedLoopResult",
    "DEFAULT_MARGIN",
    "FALLBACKS",
    "METHODS",
    "PID",
    "SOLVERS",
    "OneStepAhead",
    "StepInfo",
    "TransitionControlResult",
    "TransitionController",
    "as_box",
    "check_model",
    "closed_loop",
    "one_step_ahead",
    "one_step_cost",
    "simulate_transition_control",
    "split_theta",
    "tune_pid",
    "weighted_one_step_ahead",
]
