"""Piecewise-affine ARX plants of section 3.6: (3.18) and (3.22).

The active region follows from the regressor, so ``mode_of(x, u)`` returns
it and ``simulate`` reports it in ``SimulationResult.mode`` (numbered from 0:
the thesis's X_1 is mode 0).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from pwaopt._validation import check_real

from ._arx import ArxPlant, linear_rhs
from ._base import register

__all__ = ["PWA1", "PWA2"]


@register("pwa1")
class PWA1(ArxPlant):
    """Piecewise affine system 1, (3.18), after Juloski et al. [30].

    ``y(t+1) = 2 y(t) + 10 + eta(t)`` if ``y(t) in [-10, 0)`` (mode 0) and
    ``-1.5 y(t) + 10 + eta(t)`` if ``y(t) in [0, 10]`` (mode 1).  The thesis's
    noise eta(t) is an equation error: pass ``simulate(process_noise=std)``.

    Choices where the thesis is silent:

    * the initial output is ``y0 = 1.0`` (a parameter).  Both slopes exceed
      one in magnitude, so trajectories are chaotic and cover both regions;
      ``y0 = 0`` would fall on the period-3 orbit 0, 10, -5 instead;
    * outside [-10, 10] (reachable only through noise) the sign rule
      ``y < 0`` -> mode 0 continues the regions;
    * the plant has one input that does not enter the dynamics, so that the
      over-parameterised regressors of Table 3.4 (u random in [-10, 10],
      ``default_input_range``) can be formed.

    ``true_theta`` is ``[[2, 10], [-1.5, 10]]`` with ``na = 1, nb = 0``, affine.
    """

    equation = "(3.18): y(t+1) = 2y(t) + 10 if y(t) in [-10, 0), -1.5y(t) + 10 if y(t) in [0, 10]"
    default_input_range = (-10.0, 10.0)
    na = 1
    nb = 0
    affine = True

    def __init__(self, y0: float = 1.0) -> None:
        theta = np.array([[2.0, 10.0], [-1.5, 10.0]])
        self.true_theta = theta
        super().__init__(
            na=1,
            nb=0,
            rhs=linear_rhs(theta, affine=True),
            switching="state",
            n_modes=2,
            region=lambda x: ca.if_else(x[0] < 0, 0, 1),
            y0=check_real(y0, "y0"),
        )


@register("pwa2")
class PWA2(ArxPlant):
    """Piecewise affine system 2, (3.22), fourth order in y and u.

    ``y(t+1) = theta_m^T [y(t), ..., y(t-3), u(t), ..., u(t-3), 1]`` with the
    parameters of section 3.6.2; region X_1 (mode 0) when
    ``h^T x(t) < 0`` and X_2 (mode 1) when ``h^T x(t) >= 0``, with
    ``h = 0.2 [1 ... 1]^T`` and ``x(t) = [y(t), ..., y(t-3), u(t), ..., u(t-3)]``.
    Zero initial values; random input in [-13, 13]; test input (3.23).

    ``true_theta`` rows are ``[-a_m3, -a_m2, -a_m1, -a_m0, b_m3, b_m2, b_m1,
    b_m0, c_m0]`` (na = nb = 4, affine).  Subsystem 1 alone is unstable
    (a root of modulus 1.03); the switched system stays bounded under the
    thesis's inputs.
    """

    equation = "(3.22): y(t+1) = phi(t)^T theta_m, m = 1 if h^T x(t) < 0 else 2, h = 0.2*ones(8)"
    default_input_range = (-13.0, 13.0)
    na = 4
    nb = 4
    affine = True

    def __init__(self) -> None:
        theta = np.array(
            [
                [-0.2, -0.8, -0.7, -0.1, 0.3, 0.5, 0.6, 0.3, 1.2],
                [-0.6, -0.4, -0.9, -0.3, 0.7, 0.05, 0.2, 0.4, 1.7],
            ]
        )
        self.true_theta = theta
        self.h_region = 0.2 * np.ones(8)
        hv = ca.DM(self.h_region)
        super().__init__(
            na=4,
            nb=4,
            rhs=linear_rhs(theta, affine=True),
            switching="state",
            n_modes=2,
            region=lambda x: ca.if_else(ca.dot(hv, x) < 0, 0, 1),
        )
