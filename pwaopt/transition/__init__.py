"""N^p input-output transition models of switched state-space systems (thesis chapter 5).

* :mod:`~.model`: :class:`TransitionModel`, one model (5.39).
* :mod:`~.linear`: the exact models (5.39) of a switched linear system, numeric
  or symbolic (CasADi SX).
* :mod:`~.simulate`: the switched simulation and the check of the models against it.
* :mod:`~.nonlinear`: local models of switched nonlinear systems by
  linearisation at the origin (section 5.6) and their simulation.

* :mod:`~.identification`: the N^p-model identification set-up (section 5.5.2).
* :mod:`~.file_format`: the JSON files of ``pwaopt transition`` (a switched
  system in, its models out).

Control with these models (section 5.5.1) is :mod:`pwaopt.control.transition_control`.
"""

from pwaopt.transition.file_format import (
    SwitchedSystem,
    read_switched_system,
    read_transition_models,
    write_transition_models,
)
from pwaopt.transition.identification import NpModelMatch, NpModelSetup, np_model_setup
from pwaopt.transition.linear import (
    DEFAULT_TOL,
    observability_matrix,
    symbolic_observable_canonical,
    transition_models,
)
from pwaopt.transition.model import TransitionModel
from pwaopt.transition.nonlinear import (
    NonlinearTransitionModel,
    linearize_switched,
    local_transition_models,
    nonlinear_transition_models,
    simulate_switched_nonlinear,
)
from pwaopt.transition.simulate import simulate_switched, verify_transition_models

__all__ = [
    "DEFAULT_TOL",
    "NonlinearTransitionModel",
    "NpModelMatch",
    "NpModelSetup",
    "SwitchedSystem",
    "TransitionModel",
    "linearize_switched",
    "local_transition_models",
    "nonlinear_transition_models",
    "np_model_setup",
    "observability_matrix",
    "read_switched_system",
    "read_transition_models",
    "simulate_switched",
    "simulate_switched_nonlinear",
    "symbolic_observable_canonical",
    "transition_models",
    "verify_transition_models",
    "write_transition_models",
]
