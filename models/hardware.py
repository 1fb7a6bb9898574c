"""Simulated stand-ins for the two laboratory plants of section 3.7.

The thesis identified a geared electric motor (section 3.7.1) and a single-link
robotic arm (section 3.7.2) from measurements on hardware.  These classes are
physical simulation models of those set-ups, not the hardware: their
parameters are representative values chosen (and documented in
:class:`MotorParameters` and :class:`ArmParameters`) so that the simulated
plants behave like the thesis describes; they are not data-sheet or measured
values.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg

from pwaopt._validation import check_int, check_real

from ._base import CasadiPlant, register

__all__ = ["ArmParameters", "DCMotor", "MotorParameters", "RobotArm"]


@dataclass(frozen=True)
class MotorParameters:
    """Parameters of the simulated geared motor of section 3.7.1.

    Attributes
    ----------
    resistance : float
        Armature resistance R [ohm].
    inductance : float
        Armature inductance L [H] (electrical time constant L/R = 0.16 ms).
    torque_constant : float
        Torque constant K_t [N m / A], equal to the back-EMF constant K_e
        [V s / rad] (a speed constant of about 352 rpm/V).
    friction : float
        Viscous friction at the motor shaft b [N m s].
    inertia : float
        Total inertia reflected to the motor shaft J [kg m^2] (rotor, gear
        and load / (efficiency * ratio^2)).  Chosen, with ``amplifier_gain``,
        so that the small-signal dynamics are those of the linear subsystem
        of (3.43), v(t+1) = 0.948 v(t) + 0.283 u(t): mechanical time constant
        J R / (K_t K_e + R b) = 0.375 s = -ts / ln(0.948).
    amplifier_gain : float
        Gain K_a [V/V] of the servo amplifier from the command u to the
        winding voltage: a small-signal gain of 5.44 rad/s per volt of u at
        the output shaft, the static gain 0.283 / (1 - 0.948) of (3.43).
    max_voltage : float
        Output limit of the amplifier [V]; it causes the velocity saturation:
        max_voltage / (K_e * ratio) is about 15.7 rad/s at the output shaft
        (17000 rpm at the motor), reached from u of about 2.9 V.
    gear_ratio : float
        Gear-head reduction (113:1).
    counts_per_turn : int
        Encoder counts per motor revolution (500 pulses/turn, counted
        without quadrature multiplication).
    velocity_window : float
        Time [s] over which the encoder counts are differenced to estimate
        the velocity, ``0 < velocity_window <= ts``.  The thesis only says
        the velocity "can then be calculated" from the measured angle; we
        take the difference over the last 1 ms, one step of a 1 kHz
        real-time controller, whose latest value is recorded at 50 Hz.  It
        gives a nearly instantaneous velocity quantised in steps of
        2 pi / (500 * 0.001 * 113) = 0.11 rad/s (the measurement noise of the
        set-up).  ``velocity_window = ts`` (differences of the 50 Hz samples,
        steps of 0.0056 rad/s) instead averages the velocity over the
        sampling interval, which adds a u(t-1) term to the dynamics: the
        first-order model (3.40) then misses it (one-step Fit about 95.7 %
        in the linear region against the thesis's 97-98 %), and a two-mode
        LHM splits the data by the sign of that error instead of into a
        linear and a saturated regime.
    ts : float
        Sampling time [s] (50 Hz).
    """

    resistance: float = 0.5
    inductance: float = 8.0e-5
    torque_constant: float = 0.0271
    friction: float = 1.0e-6
    inertia: float = 5.50e-4
    amplifier_gain: float = 16.66
    max_voltage: float = 48.0
    gear_ratio: float = 113.0
    counts_per_turn: int = 500
    velocity_window: float = 0.001
    ts: float = 0.02

    def __post_init__(self) -> None:
        for name in ("resistance", "inductance", "torque_constant", "inertia", "amplifier_gain", "max_voltage",
                     "gear_ratio", "ts"):
            check_real(getattr(self, name), name, minimum=0.0, strict=True)
        check_real(self.friction, "friction", minimum=0.0)
        check_int(self.counts_per_turn, "counts_per_turn", minimum=1)
        window = check_real(self.velocity_window, "velocity_window", minimum=0.0, strict=True)
        if window > self.ts:
            raise ValueError(f"velocity_window must be at most ts = {self.ts}, got {window}")


@register("dc-motor")
class DCMotor(CasadiPlant):
    """Simulated stand-in for the geared electric motor with velocity saturation (3.7.1).

    The thesis's testbed was a Maxon EC-powermax 30 with a 113:1 gear head
    and a 500 pulses/turn encoder, sampled at 50 Hz; its identified PWARX
    model is (3.40)/(3.43).  This class simulates:

    * a voltage-limited amplifier ``V = clip(K_a u, -V_max, V_max)`` (the
      source of the velocity saturation);
    * armature electrical and mechanical dynamics
      ``L di/dt = V - R i - K_e w``, ``J dw/dt = K_t i - b w``,
      ``d theta/dt = w`` (motor side), discretised exactly for a
      zero-order-hold voltage;
    * the encoder: the velocity output is estimated from the counts,
      ``v(t) = (c(t) - c(t - w)) * 2 pi / counts_per_turn / (w * ratio)``
      with ``c = floor(theta / (2 pi / counts_per_turn))`` and the window
      ``w = velocity_window`` (1 ms), in rad/s at the output shaft.

    State ``[i, w, theta, theta(t - velocity_window)]``, zero initially;
    input u in volts (held over each sampling interval);
    output v in rad/s.  The plant is unswitched (``n_modes is None``): the
    two affine regimes of (3.43) emerge from the saturation.
    ``default_input_range`` is the 5 V amplitude of the training chirp.

    Parameters
    ----------
    params : MotorParameters, optional
        Physical parameters; keyword arguments override single fields,
        e.g. ``DCMotor(counts_per_turn=2000)``.
    """

    equation = "(3.40)/(3.43): geared DC motor with voltage-limited amplifier, v from 500-count encoder"
    default_input_range = (-5.0, 5.0)

    def __init__(self, params: MotorParameters | None = None, **overrides: Any) -> None:
        p = dataclasses.replace(params or MotorParameters(), **overrides)
        self.params = p
        if not 0.0 < p.velocity_window <= p.ts:
            raise ValueError(
                f"velocity_window must be in (0, ts] = (0, {p.ts}], got {p.velocity_window}")
        R, L, K, b, J = p.resistance, p.inductance, p.torque_constant, p.friction, p.inertia
        A = np.array([[-R / L, -K / L, 0.0], [K / J, -b / J, 0.0], [0.0, 1.0, 0.0]])
        B = np.array([[1.0 / L], [0.0], [0.0]])

        def zoh(seconds: float) -> tuple[np.ndarray, np.ndarray]:
            M = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 4))]]) * seconds)
            return M[:3, :3], M[:3, 3:]

        # the interval [t, t + ts) in two parts: up to the start of the next
        # velocity window (where theta is remembered), then the window itself
        A1, B1 = zoh(p.ts - p.velocity_window)
        A2, B2 = zoh(p.velocity_window)
        q = 2.0 * np.pi / p.counts_per_turn

        x = ca.SX.sym("x", 4)
        u = ca.SX.sym("u", 1)
        m = ca.SX.sym("mode")
        volt = ca.fmin(ca.fmax(p.amplifier_gain * u[0], -p.max_voltage), p.max_voltage)
        mid = ca.mtimes(ca.DM(A1), x[:3]) + ca.DM(B1) * volt
        x_next = ca.vertcat(ca.mtimes(ca.DM(A2), mid) + ca.DM(B2) * volt, mid[2])
        v = (ca.floor(x[2] / q) - ca.floor(x[3] / q)) * q / (p.velocity_window * p.gear_ratio)
        f = ca.Function("f", [x, u, m], [x_next], ["x", "u", "mode"], ["x_next"])
        h = ca.Function("h", [x], [v], ["x"], ["y"])
        super().__init__(f=f, h=h, x0=np.zeros(4), ts=p.ts)
        # the encoder's velocity estimate without quantisation (h's gradient is zero almost everywhere)
        self.smooth_output = ca.Function("v", [x], [(x[2] - x[3]) / (p.velocity_window * p.gear_ratio)])

    @property
    def max_velocity(self) -> float:
        """Steady-state output-shaft velocity at the amplifier limit [rad/s]."""
        p = self.params
        k = p.torque_constant
        return p.max_voltage * k / ((p.resistance * p.friction + k * k) * p.gear_ratio)


@dataclass(frozen=True)
class ArmParameters:
    """Parameters of the simulated single-link robotic arm of section 3.7.2.

    Attributes
    ----------
    inertia : float
        J, inertia of motor shaft, rod and pendulum [kg m^2].
    damping : float
        beta, viscous damping [N m s].
    mass, length, gravity : float
        M [kg], l [m] (pivot to centre of gravity), g [m/s^2].
    motor_gain : float
        K, torque per volt [N m / V].
    kp, kd : float
        PD gains [V/rad], [V s/rad] of the stabilising loop
        ``v = kp (r - alpha) - kd dalpha/dt``.  They place the closed loop,
        linearised about alpha = pi, at about 0.67 Hz with damping ratio 0.5.
    max_voltage : float
        Saturation of the motor voltage v [V].
    ts : float
        Sampling time [s] (10 Hz).
    substeps : int
        RK4 steps per sampling interval.
    """

    inertia: float = 0.05
    damping: float = 0.1
    mass: float = 0.3
    length: float = 0.15
    gravity: float = 9.81
    motor_gain: float = 0.5
    kp: float = 2.65
    kd: float = 0.22
    max_voltage: float = 10.0
    ts: float = 0.1
    substeps: int = 10

    def __post_init__(self) -> None:
        for name in ("inertia", "max_voltage", "ts"):
            check_real(getattr(self, name), name, minimum=0.0, strict=True)
        for name in ("damping", "mass", "length", "gravity"):
            check_real(getattr(self, name), name, minimum=0.0)
        for name in ("motor_gain", "kp", "kd"):
            check_real(getattr(self, name), name)
        check_int(self.substeps, "substeps", minimum=1)


@register("robot-arm")
class RobotArm(CasadiPlant):
    """Simulated stand-in for the single-link robotic arm, (3.44) with its PD loop.

    Pendulum law (3.44), ``J alpha'' = -beta alpha' - M g l sin(alpha) + K v``,
    operated near alpha = pi (the upright, open-loop unstable position, about
    which the references (3.49), (3.51), (4.28), (4.29) move).  The thesis
    stabilises the arm with a PD-type controller before identifying it.

    Choice: the plant input is the PD loop's reference r(t) [rad] (the signal
    the thesis sets to (3.49) and (3.51)); the PD law
    ``v = clip(kp (r - alpha) - kd alpha', -V_max, V_max)`` acts
    continuously inside the sampling interval (dSPACE loop much faster than
    the 10 Hz data), r is held over the interval and the motion is
    integrated with RK4.  With ``pd=False`` the input is the motor voltage v
    and the plant is the bare (unstable near pi) pendulum.

    State ``[alpha, alpha']``, initially ``[pi, 0]`` (at rest upright, the
    equilibrium for r = pi); output alpha [rad]; 10 Hz sampling.  Unswitched.

    Parameters
    ----------
    params : ArmParameters, optional
        Physical parameters; keyword arguments override single fields.
    pd : bool, default True
        Whether the PD stabilising loop is part of the plant.
    """

    equation = (
        "(3.44): J alpha'' = -beta alpha' - M g l sin(alpha) + K v, "
        "PD loop v = kp(r - alpha) - kd alpha'"
    )

    def __init__(
        self, params: ArmParameters | None = None, *, pd: bool = True, **overrides: Any
    ) -> None:
        p = dataclasses.replace(params or ArmParameters(), **overrides)
        self.params = p
        self.pd = bool(pd)
        x = ca.SX.sym("x", 2)
        u = ca.SX.sym("u", 1)
        m = ca.SX.sym("mode")
        mgl = p.mass * p.gravity * p.length

        def rhs(s: ca.SX) -> ca.SX:
            alpha, omega = s[0], s[1]
            v = p.kp * (u[0] - alpha) - p.kd * omega if self.pd else u[0]
            v = ca.fmin(ca.fmax(v, -p.max_voltage), p.max_voltage)
            acc = (-p.damping * omega - mgl * ca.sin(alpha) + p.motor_gain * v) / p.inertia
            return ca.vertcat(omega, acc)

        dt = p.ts / p.substeps
        s = x
        for _ in range(p.substeps):
            k1 = rhs(s)
            k2 = rhs(s + dt / 2 * k1)
            k3 = rhs(s + dt / 2 * k2)
            k4 = rhs(s + dt * k3)
            s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        f = ca.Function("f", [x, u, m], [s], ["x", "u", "mode"], ["x_next"])
        h = ca.Function("h", [x], [x[0]], ["x"], ["y"])
        super().__init__(f=f, h=h, x0=np.array([np.pi, 0.0]), ts=p.ts)
