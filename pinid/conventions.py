"""Coordinates and sign conventions of the planar gait model — the one place that defines them.

* Sagittal plane = URDF x–z plane: x forward (walking direction), z up, gravity along −z.
  Every revolute axis is along ±y.
* Generalised coordinates (nq = nv = 9), in this order::

      q = [pelvis_x, pelvis_z, trunk, r_hip, r_knee, r_ankle, l_hip, l_knee, l_ankle]

  ``pelvis_x``/``pelvis_z`` are world coordinates of the hip joint centre (m); the rest are
  angles (rad). Both hips sit at one point (the pelvis), as in gait2d.
* ``trunk`` is the absolute HAT segment angle from vertical, positive when leaning forward (top
  of the trunk toward +x). A rotation by θ about +y maps (x, z) to (x cos θ + z sin θ,
  −x sin θ + z cos θ), so the trunk joint axis is +y.
* Hip flexion, knee flexion and ankle plantarflexion are positive (the Moore 2015 names
  ``Hip.Flexion``, ``Knee.Flexion``, ``Ankle.PlantarFlexion``). A downward segment rotated
  about +y swings backward, so the hip axis is −y (flexion brings the knee forward), the knee
  axis is +y (flexion brings the foot back) and the ankle axis is +y (plantarflexion lowers the
  toe, which points along +x).
* All angles zero = upright standing, segments vertical, feet flat.
* Treadmill frame: the body walks in place; the belt surface moves at −v_belt(t).
"""

from __future__ import annotations

COORDINATES: tuple[str, ...] = (
    "pelvis_x",
    "pelvis_z",
    "trunk",
    "r_hip",
    "r_knee",
    "r_ankle",
    "l_hip",
    "l_knee",
    "l_ankle",
)
"""Names of q (and of the URDF joints), in model order."""

LEG_JOINTS: tuple[str, ...] = COORDINATES[3:]
"""The six actuated leg joints (τ has this order)."""

SIDES: tuple[str, ...] = ("r", "l")

JOINT_AXIS_Y: dict[str, float] = {"trunk": 1.0, "hip": -1.0, "knee": 1.0, "ankle": 1.0}
"""Sign of the y component of each revolute axis (see module docstring)."""

CONTACT_FRAMES: tuple[str, ...] = ("r_heel", "r_toe", "l_heel", "l_toe")
"""Contact points, right then left, heel then toe."""

PELVIS_FRAME = "pelvis"

MOORE_NAMES: dict[str, str] = {
    "hip": "Hip.Flexion",
    "knee": "Knee.Flexion",
    "ankle": "Ankle.PlantarFlexion",
}
"""Moore, Hnat & van den Bogert (2015) column stems of the joint angles."""

GRAVITY_MPS2 = 9.81
