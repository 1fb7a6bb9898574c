"""Stability analysis of identified PWARX models and their closed loops (thesis section 6.2, items 3-4).

* :mod:`~.systems`: :class:`PWASystem`, an autonomous piecewise-affine system;
  :func:`model_system` (a PWARX model under constant input) and
  :func:`closed_loop_system` (a Classifier II model under the law (4.10) of
  its active mode, Method V, with a constant reference).
* :mod:`~.lyapunov`: :func:`lyapunov`, a common quadratic or piecewise-quadratic
  Lyapunov function by semidefinite programming (Johansson-Rantzer LMIs with
  the S-procedure on the regions) through cvxpy, checked independently, or
  "not found".

cvxpy and an SDP solver are optional: ``pip install 'pwaopt[analysis]'``;
:func:`lyapunov` says so when they are missing.
"""

from pwaopt.analysis.lyapunov import KINDS, LyapunovResult, lyapunov, transitions
from pwaopt.analysis.systems import PWASystem, closed_loop_system, model_system

__all__ = [
    "KINDS",
    "LyapunovResult",
    "PWASystem",
    "closed_loop_system",
    "lyapunov",
    "model_system",
    "transitions",
]
