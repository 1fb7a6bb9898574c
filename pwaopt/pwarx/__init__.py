"""PWARX models: identification in two steps, smooth gating, refinement, order selection.

===========================  ===================================================
module                       job
===========================  ===================================================
:mod:`~.layout`              where y, u and the constant sit in x(t), phi(t), x~(t)
:mod:`~.base`                :class:`PWARXModelBase`, what hard and smooth models share
:mod:`~.estimator`           :class:`PWARX`, identified in two steps (chapter 3)
:mod:`~.kernels`             one-step and free-run loops shared by hard and smooth models
:mod:`~.model_file`          the model-file codec: every format, :func:`load_model`
:mod:`~.smooth`              :class:`SmoothPWARX`, the softmax-gated model
:mod:`~.refine`              :func:`refine`, simulation-error refinement (IPOPT)
:mod:`~.hard`                :func:`~.hard.refine_hard`, free-run refinement of a hard model, partition fixed
:mod:`~.joint`               :func:`joint_identify`, joint refinement of partition and submodels
:mod:`~.joint_descent`       the joint refinement's descent and split-merge trials
:mod:`~.joint_moves`         the joint refinement's partition moves (local, global)
:mod:`~.stability`           Schur-stable autoregressive parts with a margin (reflection coefficients)
:mod:`~.selection`           :func:`select_order`, choice of N, na, nb and of the partition family
:mod:`~.predictability`      how long a free run can follow its plant (Lyapunov exponent, horizon)
===========================  ===================================================
"""

from pwaopt.exceptions import DivergenceWarning, SimulationDivergedWarning
from pwaopt.pwarx.base import PWARXModelBase
from pwaopt.pwarx.estimator import DEFAULT_CLASSIFIER, PWARX, REFINEMENTS, SCORE_KINDS
from pwaopt.pwarx.joint import JointResult, joint_fit, joint_identify
from pwaopt.pwarx.kernels import saturate
from pwaopt.pwarx.layout import REGRESSORS, RegressorLayout, regressor_layout
from pwaopt.pwarx.model_file import FILE_FORMAT, FORMAT_VERSION, FORMATS, load_model
from pwaopt.pwarx.predictability import lyapunov_exponent, predictability_horizon
from pwaopt.pwarx.refine import RefineResult, refine, simulation_cost
from pwaopt.pwarx.selection import PARTITION_GRID, OrderSelection, select_order
from pwaopt.pwarx.smooth import SmoothPWARX
from pwaopt.pwarx import hard as hard  # po.pwarx.hard.refine_hard, as the messages and docs name it

__all__ = [
    "DEFAULT_CLASSIFIER",
    "FILE_FORMAT",
    "FORMATS",
    "FORMAT_VERSION",
    "PARTITION_GRID",
    "PWARX",
    "PWARXModelBase",
    "REFINEMENTS",
    "REGRESSORS",
    "SCORE_KINDS",
    "DivergenceWarning",
    "JointResult",
    "OrderSelection",
    "RefineResult",
    "RegressorLayout",
    "SimulationDivergedWarning",
    "SmoothPWARX",
    "joint_fit",
    "joint_identify",
    "load_model",
    "lyapunov_exponent",
    "predictability_horizon",
    "refine",
    "regressor_layout",
    "saturate",
    "select_order",
    "simulation_cost",
]
