"""Joint ranges and actuator limits of the gait model (written into the URDF, used as the
collocation's bounds). Angles in rad, torques in N m, coordinates as :mod:`pinid.conventions`.
"""

from __future__ import annotations

import math

import numpy as np

from .conventions import SIDES

JOINT_LIMITS_RAD: dict[str, tuple[float, float]] = {
    "trunk": (-math.pi / 2, math.pi / 2),
    "hip": (math.radians(-30.0), math.radians(120.0)),
    "knee": (math.radians(-10.0), math.radians(140.0)),
    "ankle": (math.radians(-40.0), math.radians(50.0)),
}
"""Physiological joint ranges (rad) of the URDF's revolute joints."""

EFFORT_LIMIT_NM = 1500.0
"""Torque limit of each leg joint (N m): the URDF's effort limit and the collocation's bound on
open-loop torques."""

VELOCITY_LIMIT_RADPS = 20.0
"""The URDF's joint velocity limit (rad/s); the collocation bounds every velocity (m/s for the
pelvis) by it."""

PELVIS_X_RANGE_M = (-1000.0, 1000.0)
PELVIS_Z_RANGE_M = (0.0, 3.0)
"""The URDF's ranges of the prismatic root joints (m)."""

COLLOCATION_PELVIS_X_M = (-2.0, 2.0)
"""Pelvis x box (m) of the collocation: the body walks in place on the treadmill."""

COLLOCATION_TRUNK_RAD = (-0.6, 0.6)
"""Trunk lean range (rad) of the collocation, narrower than the URDF's."""


def joint_bounds(leg_length_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (9) of q in collocation: a pelvis box (pelvis height 0.5–1.1
    leg lengths), the trunk range and the leg joints' ranges."""
    lower = [COLLOCATION_PELVIS_X_M[0], 0.5 * leg_length_m, COLLOCATION_TRUNK_RAD[0]]
    upper = [COLLOCATION_PELVIS_X_M[1], 1.1 * leg_length_m, COLLOCATION_TRUNK_RAD[1]]
    for _side in SIDES:
        for joint in ("hip", "knee", "ankle"):
            lower.append(JOINT_LIMITS_RAD[joint][0])
            upper.append(JOINT_LIMITS_RAD[joint][1])
    return np.array(lower), np.array(upper)
