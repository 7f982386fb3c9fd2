"""Locomotion controller of the gait paper (section 2.3): foot placement, swing-leg IK, PD.

The stance leg's hip, knee and ankle and the swing ankle get open-loop torques (decision
variables of the collocation). The swing hip and knee track reference angles by PD (Eq. 6); the
references come from inverse kinematics (Eq. 5) of the swing path (Eq. 4,
:mod:`pinid.swing_path`), which runs from the ankle position at toe-off to the desired foot
placement (Eq. 3). Phases come from the data's gait events, so nothing here branches on a
decision variable: every function is smooth in states and gains and works on CasADi symbols.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .conventions import COORDINATES, GRAVITY_MPS2
from .errors import InputError, check_number
from .swing_path import SwingPath

GAIN_NAMES: tuple[str, ...] = ("P1", "P2", "Kp_hip", "Kd_hip", "Kp_knee", "Kd_knee")
GAIN_UNITS: dict[str, str] = {"P1": "-", "P2": "-", "Kp_hip": "N m/rad", "Kd_hip": "N m s/rad",
                              "Kp_knee": "N m/rad", "Kd_knee": "N m s/rad"}
GAIN_BOUNDS: dict[str, tuple[float, float]] = {
    "P1": (-5.0, 5.0), "P2": (-5.0, 5.0),
    "Kp_hip": (500.0, 5000.0), "Kd_hip": (100.0, 1000.0),
    "Kp_knee": (500.0, 5000.0), "Kd_knee": (100.0, 1000.0),
}
"""Bounds of the reference code (DESIGN.md), the identification's defaults."""


GAIN_LIMITS: dict[str, tuple[float, float]] = {
    "P1": (-10.0, 10.0), "P2": (-10.0, 10.0),
    "Kp_hip": (0.0, 20000.0), "Kd_hip": (0.0, 4000.0),
    "Kp_knee": (0.0, 20000.0), "Kd_knee": (0.0, 4000.0),
}
"""What a :class:`Gains` may hold: P1, P2 (–) within twice the identification's bounds; PD gains
positive (a negative stiffness or damping pushes the leg away from its reference) and at most
four times their bounds' upper ends (20 kN m/rad holds 300 N m, a strong hip's torque, at
0.9° of error)."""


@dataclass(frozen=True)
class Gains:
    """Gains: foot placement P1, P2 (–), swing hip/knee PD (N m/rad, N m s/rad).

    Raises :class:`~pinid.errors.InputError` naming the gain if one is not a finite number
    within :data:`GAIN_LIMITS` (PD gains strictly positive).
    """

    P1: float = 0.7
    P2: float = 0.85
    Kp_hip: float = 1500.0
    Kd_hip: float = 150.0
    Kp_knee: float = 1000.0
    Kd_knee: float = 120.0

    def __post_init__(self) -> None:
        for name in GAIN_NAMES:
            low, high = GAIN_LIMITS[name]
            value = check_number(f"gains.{name}", getattr(self, name), low, high,
                                 GAIN_UNITS[name])
            if name.startswith("K") and value <= 0:
                raise InputError(f"gains.{name}", f"{value:g} is not positive",
                                 f"0 < {name} <= {high:g} {GAIN_UNITS[name]}")
            object.__setattr__(self, name, value)

    def to_array(self) -> np.ndarray:
        return np.array([getattr(self, n) for n in GAIN_NAMES])

    def to_dict(self) -> dict[str, float]:
        return {n: float(getattr(self, n)) for n in GAIN_NAMES}

    @classmethod
    def from_array(cls, values) -> Gains:
        values = np.asarray(values, float).ravel()
        if values.shape != (len(GAIN_NAMES),):
            raise InputError("gains", f"has {values.size} values", ", ".join(GAIN_NAMES))
        return cls(*map(float, values))

    @classmethod
    def from_dict(cls, values: dict) -> Gains:
        """Gains from ``{"P1": ..., ...}``; missing or unknown names are errors."""
        if not isinstance(values, dict):
            raise InputError("gains", f"{type(values).__name__} is not an object",
                             ", ".join(GAIN_NAMES))
        missing = [n for n in GAIN_NAMES if n not in values]
        if missing:
            raise InputError("gains", f"missing {', '.join(missing)}", ", ".join(GAIN_NAMES))
        unknown = sorted(str(n) for n in values if n not in GAIN_NAMES)
        if unknown:
            raise InputError("gains", f"unknown names {', '.join(unknown)}",
                             ", ".join(GAIN_NAMES))
        return cls(**{n: values[n] for n in GAIN_NAMES})


def _index(name: str) -> int:
    return COORDINATES.index(name)


def ankle_relative_to_pelvis(q, side: str, thigh_m: float, shank_m: float):
    """(x, z) of the ``side`` ankle relative to the hip centre, world axes (m) — Eq. 5 forward.

    Absolute thigh angle from vertical (forward positive) = hip − trunk; shank = thigh − knee.
    """
    thigh = q[_index(f"{side}_hip")] - q[_index("trunk")]
    shank = thigh - q[_index(f"{side}_knee")]
    return (thigh_m * ca.sin(thigh) + shank_m * ca.sin(shank),
            -thigh_m * ca.cos(thigh) - shank_m * ca.cos(shank))


def _smooth_min(a, b, width: float):
    return (a + b - ca.sqrt((a - b) ** 2 + width**2)) / 2


def swing_leg_ik(x, z, trunk, thigh_m: float, shank_m: float):
    """Hip and knee angles (rad) that put the ankle at (x, z) relative to the pelvis (Eq. 5).

    Knee-forward solution (knee flexion ≥ 0); reach is smoothly limited just short of full
    extension so the result stays differentiable.
    """
    reach2 = x * x + z * z
    cos_knee = (reach2 - thigh_m**2 - shank_m**2) / (2 * thigh_m * shank_m)
    cos_knee = _smooth_min(cos_knee, 1.0 - 1e-3, 1e-4)
    cos_knee = -_smooth_min(-cos_knee, 1.0 - 1e-3, 1e-4)
    knee = ca.acos(cos_knee)
    thigh = ca.atan2(x, -z) + ca.atan2(shank_m * ca.sin(knee), thigh_m + shank_m * ca.cos(knee))
    return thigh + trunk, knee


def foot_placement(P1, P2, pelvis_x_rel_m, pelvis_xdot_rel_mps, leg_length_m: float,
                   time_left_s):
    """Desired foot placement (m, relative to the stance foot) at the end of swing (Eq. 3).

    x_ifp = P1·x_p/L + P2·ẋ_p/(ω0·L), x_fp = L·x_ifp·exp(ω0·Δt), ω0 = sqrt(g/L).
    """
    omega0 = math.sqrt(GRAVITY_MPS2 / leg_length_m)
    instantaneous = P1 * pelvis_x_rel_m / leg_length_m + P2 * pelvis_xdot_rel_mps / (
        omega0 * leg_length_m)
    return leg_length_m * instantaneous * ca.exp(omega0 * time_left_s)


def pelvis_at_touchdown(pelvis_x_rel_m, pelvis_xdot_rel_mps, leg_length_m: float, time_left_s):
    """Pelvis position relative to the stance foot after Δt (m), linear inverted pendulum."""
    omega0 = math.sqrt(GRAVITY_MPS2 / leg_length_m)
    phase = omega0 * time_left_s
    return pelvis_x_rel_m * ca.cosh(phase) + pelvis_xdot_rel_mps / omega0 * ca.sinh(phase)


@dataclass(frozen=True)
class SwingController:
    """Swing-leg reference generator for one body (segment lengths, leg length, path shape)."""

    thigh_m: float
    shank_m: float
    leg_length_m: float
    path: SwingPath

    def reference(self, q, v, q_start, swing_side: str, tau, time_left_s, P1, P2):
        """Reference (hip, knee) angles (rad) of the swing leg at normalised swing time τ.

        ``q_start`` is the configuration at the swing's toe-off node; the stance leg is the
        other one. Works on CasADi symbols (q, v, q_start, gains) and numbers alike.
        """
        stance_side = "l" if swing_side == "r" else "r"
        stance_x, stance_z = ankle_relative_to_pelvis(q, stance_side, self.thigh_m, self.shank_m)
        stance_xdot = _time_derivative(
            lambda qq: ankle_relative_to_pelvis(qq, stance_side, self.thigh_m, self.shank_m)[0],
            q, v)
        # Pelvis relative to the stance foot; its velocity includes the joint motion only,
        # because the stance foot and the pelvis share the root translation.
        pelvis_x, pelvis_xdot = -stance_x, -stance_xdot
        placement = foot_placement(P1, P2, pelvis_x, pelvis_xdot, self.leg_length_m,
                                   time_left_s)
        # The placement is relative to the stance foot at touchdown, the swing path relative to
        # the pelvis: subtract where the pelvis will be then (linear inverted pendulum), and aim
        # at the height the pelvis will have over the stance foot then (same stance-leg reach).
        pelvis_then = pelvis_at_touchdown(pelvis_x, pelvis_xdot, self.leg_length_m, time_left_s)
        target_x = placement - pelvis_then
        reach2 = stance_x**2 + stance_z**2
        target_z = -ca.sqrt(reach2 - _smooth_min(pelvis_then**2, 0.75 * reach2, 1e-3))
        start = ankle_relative_to_pelvis(q_start, swing_side, self.thigh_m, self.shank_m)
        x, z = self.path.evaluate(tau, start, (target_x, target_z), self.leg_length_m)
        return swing_leg_ik(x, z, q[_index("trunk")], self.thigh_m, self.shank_m)


def _time_derivative(function, q, v):
    """d/dt function(q) = ∂function/∂q · v, for CasADi or numeric q, v."""
    if isinstance(q, ca.SX | ca.MX):
        return ca.jtimes(function(q), q, v)
    q_sym = ca.SX.sym("q", len(COORDINATES))
    v_sym = ca.SX.sym("v", len(COORDINATES))
    f = ca.Function("d_dt", [q_sym, v_sym], [ca.jtimes(function(q_sym), q_sym, v_sym)])
    return f(np.asarray(q, float), np.asarray(v, float))


def pd_torque(Kp, Kd, reference, reference_rate, angle, rate):
    """PD tracking torque (N m), Eq. 6."""
    return Kp * (reference - angle) + Kd * (reference_rate - rate)
