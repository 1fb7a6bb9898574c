"""Plant catalogue: every system of the thesis, built as CasADi graphs.

>>> from pwaopt import models
>>> models.names()[:3]
['dc-motor', 'nl1', 'nl2']
>>> plant = models.get("nl2")
>>> y = plant.simulate([0.5, 1.0, -0.3])

Each plant implements :class:`pwaopt.plant.Plant` through
:class:`CasadiPlant` (``f``, ``h`` CasADi functions, fast ``simulate``).
Plants are registered with :func:`register`; :func:`names` lists them.

=====================  ============================================  ==========
name                   system                                        thesis
=====================  ============================================  ==========
``switched-linear``    four random switched 2nd-order ARX             (2.54)
``switched-nonlinear`` three random switched nonlinear                (2.68)
``pwa1``               PWARX, two regions of y(t)                     (3.18)
``pwa2``               PWARX, 4th order, hyperplane regions           (3.22)
``nl1``                y/(1+y^2) + u^3                                (3.24)
``nl2``                second-order nonlinear ARX                     (3.28)
``nl3``                Narendra-Li state-space benchmark              (3.35)
``dc-motor``           geared motor, velocity saturation (simulated)  (3.40)
``robot-arm``          pendulum arm with PD loop (simulated)          (3.44)
``ss-5.20``            switched canonical state space, sec. 5.5.1     (5.20)
``ss-5.71``            switched linear state space                    (5.71)
``ss-nl-5.77``         switched nonlinear state space                 (5.77)
=====================  ============================================  ==========
"""

from __future__ import annotations

from typing import Any

from . import hardware, nonlinear, pwa, switched  # noqa: F401  (registers the plants)
from ._base import REGISTRY, CasadiPlant, SimulationResult, register
from .hardware import ArmParameters, MotorParameters

__all__ = [
    "ArmParameters",
    "CasadiPlant",
    "MotorParameters",
    "SimulationResult",
    "get",
    "names",
    "register",
]


def names() -> list[str]:
    """Return the catalogue names of all registered plants, sorted."""
    return REGISTRY.names()


def get(name: str, **params: Any) -> CasadiPlant:
    """Build the plant registered under ``name``.

    Parameters
    ----------
    name : str
        A name from :func:`names`.
    **params
        Keyword parameters of the plant's class (e.g. ``get("pwa1", y0=2.0)``).

    Raises
    ------
    ValueError
        If ``name`` is unknown; the message lists the known names.
    TypeError
        If a parameter is not accepted by the plant.
    """
    return REGISTRY.get(name)(**params)
