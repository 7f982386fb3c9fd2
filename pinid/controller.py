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

from .conventions import GRAVITY_MPS2
from .kinematics import (
    ankle_relative_to_pelvis,
    coordinate_index,
    smooth_min,
    swing_leg_ik,
    time_derivative,
)
from .swing_path import SwingPath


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
    scaled_time = omega0 * time_left_s
    return (pelvis_x_rel_m * ca.cosh(scaled_time)
            + pelvis_xdot_rel_mps / omega0 * ca.sinh(scaled_time))


@dataclass(frozen=True)
class SwingController:
    """Swing-leg reference generator for one body (segment lengths, leg length, path shape)."""

    thigh_m: float
    shank_m: float
    leg_length_m: float
    path: SwingPath

    def reference(self, q, v, q_start, swing_side: str, phase, time_left_s, P1, P2):
        """Reference (hip, knee) angles (rad) of the swing leg at normalised swing time
        ``phase`` = (t − t_toe_off) / T ∈ [0, 1].

        ``q_start`` is the configuration at the swing's toe-off node; the stance leg is the
        other one. Works on CasADi symbols (q, v, q_start, gains) and numbers alike.
        """
        stance_side = "l" if swing_side == "r" else "r"
        stance_x, stance_z = ankle_relative_to_pelvis(q, stance_side, self.thigh_m, self.shank_m)
        stance_xdot = time_derivative(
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
        target_z = -ca.sqrt(reach2 - smooth_min(pelvis_then**2, 0.75 * reach2, 1e-3))
        start = ankle_relative_to_pelvis(q_start, swing_side, self.thigh_m, self.shank_m)
        x, z = self.path.evaluate(phase, start, (target_x, target_z), self.leg_length_m)
        return swing_leg_ik(x, z, q[coordinate_index("trunk")], self.thigh_m, self.shank_m)


def pd_torque(Kp, Kd, reference, reference_rate, angle, rate):
    """PD tracking torque (N m), Eq. 6."""
    return Kp * (reference - angle) + Kd * (reference_rate - rate)
