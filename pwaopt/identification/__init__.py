"""First-step methods: switched least squares (LGM, LHM), online, multiple MLPs, baselines.

Importing this package registers every method under its name (see
:func:`get_method`), so :class:`pwaopt.PWARX` can use any of them: "lgm",
"lhm" (the thesis), and the baselines "algebraic" [77], "hmm-em" [24],
"clustering" [20], "bayesian" [29], "mip" [67] and "k-linreg" (Lauer 2013).  A method can also be given as an object
(:mod:`~pwaopt.identification.methods`): ``PWARX(method=LHM(n_init=10))``,
``Method("k-linreg", n_init=50)``.
"""

from pwaopt.identification.algebraic import algebraic
from pwaopt.identification.assignment import assignment_cost
from pwaopt.identification.base import (
    SwitchedFit,
    get_method,
    method_names,
    register_method,
)
from pwaopt.identification.bayesian import bayesian
from pwaopt.identification.clustering import clustering
from pwaopt.identification.hmm_em import fit_hmm, hmm_em, hmm_viterbi
from pwaopt.identification.klinreg import klinreg
from pwaopt.identification.methods import (
    LGM,
    LHM,
    METHOD_OPTIONS,
    Constraint,
    Method,
    as_method,
)
from pwaopt.identification.mip import mip
from pwaopt.identification.multiple_mlp import MultipleMLP
from pwaopt.identification.online import OnlineSwitchedLS
from pwaopt.identification.switched_ls import lgm, lhm, switched_cost

__all__ = [
    "LGM",
    "LHM",
    "METHOD_OPTIONS",
    "Constraint",
    "Method",
    "MultipleMLP",
    "OnlineSwitchedLS",
    "SwitchedFit",
    "algebraic",
    "as_method",
    "assignment_cost",
    "bayesian",
    "clustering",
    "fit_hmm",
    "get_method",
    "hmm_em",
    "hmm_viterbi",
    "klinreg",
    "lgm",
    "lhm",
    "method_names",
    "mip",
    "register_method",
    "switched_cost",
]
