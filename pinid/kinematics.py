"""Leg kinematics of the planar gait model: pure functions on CasADi symbols and numbers.

Angles follow :mod:`pinid.conventions`: the absolute thigh angle from vertical (forward
positive) is hip − trunk, the shank's is thigh − knee. Positions are in metres, world axes
(x forward, z up). The controller (:mod:`pinid.controller`), the swing-path fit
(:mod:`pinid.swing_path`) and :class:`~pinid.model.GaitModel` all use these functions.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .conventions import CONTACT_FRAMES, COORDINATES

CONTACT_AXES: tuple[int, int] = (0, 2)
"""Rows (x, z) of a 3-D frame translation that the planar model uses."""


def coordinate_index(name: str) -> int:
    """Row of coordinate ``name`` in q (:data:`~pinid.conventions.COORDINATES`)."""
    return COORDINATES.index(name)


def ankle_relative_to_pelvis(q, side: str, thigh_m: float, shank_m: float):
    """(x, z) of the ``side`` ankle relative to the hip centre, world axes (m) — gait paper
    Eq. 5, forward. ``q`` is (9,) or 9 × n, numbers or CasADi symbols."""
    thigh = q[coordinate_index(f"{side}_hip")] - q[coordinate_index("trunk")]
    shank = thigh - q[coordinate_index(f"{side}_knee")]
    return (thigh_m * ca.sin(thigh) + shank_m * ca.sin(shank),
            -thigh_m * ca.cos(thigh) - shank_m * ca.cos(shank))


def smooth_min(a, b, width: float):
    """A smooth min(a, b): exact far from a = b, rounded over about ``width`` near it."""
    return (a + b - ca.sqrt((a - b) ** 2 + width**2)) / 2


def swing_leg_ik(x, z, trunk, thigh_m: float, shank_m: float):
    """Hip and knee angles (rad) that put the ankle at (x, z) relative to the pelvis (Eq. 5).

    Knee-forward solution (knee flexion ≥ 0); reach is smoothly limited just short of full
    extension so the result stays differentiable.
    """
    reach2 = x * x + z * z
    cos_knee = (reach2 - thigh_m**2 - shank_m**2) / (2 * thigh_m * shank_m)
    cos_knee = smooth_min(cos_knee, 1.0 - 1e-3, 1e-4)
    cos_knee = -smooth_min(-cos_knee, 1.0 - 1e-3, 1e-4)
    knee = ca.acos(cos_knee)
    thigh = ca.atan2(x, -z) + ca.atan2(shank_m * ca.sin(knee), thigh_m + shank_m * ca.cos(knee))
    return thigh + trunk, knee


def time_derivative(function, q, v):
    """d/dt function(q) = ∂function/∂q · v, for CasADi or numeric q, v (9)."""
    if isinstance(q, ca.SX | ca.MX):
        return ca.jtimes(function(q), q, v)
    q_sym = ca.SX.sym("q", len(COORDINATES))
    v_sym = ca.SX.sym("v", len(COORDINATES))
    f = ca.Function("d_dt", [q_sym, v_sym], [ca.jtimes(function(q_sym), q_sym, v_sym)])
    return f(np.asarray(q, float), np.asarray(v, float))


def contact_point_positions(frame_translation: ca.Function, frame_index, q):
    """(x, z) rows × 4 contact points (m) at q, in :data:`~pinid.conventions.CONTACT_FRAMES`
    order; ``frame_translation(q)`` gives 3 × frames, ``frame_index(name)`` a frame's column
    (:class:`~pinid.bridge.ModelFunctions`)."""
    columns = [frame_index(name) for name in CONTACT_FRAMES]
    return frame_translation(q)[list(CONTACT_AXES), columns]


def contact_point_kinematics(frame_translation: ca.Function, frame_index, q, v):
    """(positions, velocities) of the contact points, each 2 × 4 (m, m/s), rows x, z."""
    positions = contact_point_positions(frame_translation, frame_index, q)
    if isinstance(q, ca.SX | ca.MX):
        return positions, ca.jtimes(positions, q, v)
    return positions, time_derivative(
        lambda qq: contact_point_positions(frame_translation, frame_index, qq), q, v)
