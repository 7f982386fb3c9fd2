"""URDF of the planar seven-link gait model of a participant.

The root is encoded in the file (prismatic x, prismatic z, revolute pitch with massless links),
so ``nq = nv = 9`` with the coordinate order of :mod:`pinid.conventions`. Contact points (heel,
toe) and the pelvis are massless links on fixed joints, so they appear as frames. The file is
built with an XML library and written atomically; formatting is deterministic, so the same
participant always gives the same bytes.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from pathlib import Path

from .anthropometry import TABLE1, Participant, check_name, scaled_body
from .conventions import JOINT_AXIS_Y, PELVIS_FRAME, SIDES
from .io.atomic import write_text_atomic
from .io.paths import check_output_file, check_output_folder
from .limits import (
    EFFORT_LIMIT_NM,
    JOINT_LIMITS_RAD,
    PELVIS_X_RANGE_M,
    PELVIS_Z_RANGE_M,
    VELOCITY_LIMIT_RADPS,
)

LEFT_LEG_MOUNT = "left_leg_mount"
HAT_LINK = "hat"  # head-arms-trunk segment; its joint is "trunk"

_COLOURS = {
    "trunk": (0.62, 0.62, 0.66, 1.0),
    "r": (0.85, 0.27, 0.20, 1.0),
    "l": (0.20, 0.42, 0.85, 1.0),
    "skin": (0.93, 0.78, 0.66, 1.0),
}


def _num(value: float) -> str:
    text = format(float(value), ".10g")
    return "0" if text in ("-0", "0") else text


def _vec(values: Iterable[float]) -> str:
    return " ".join(_num(v) for v in values)


def _origin(parent: ET.Element, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(xyz), rpy=_vec(rpy))


def _visual(link: ET.Element, name: str, shape: str, size: dict, xyz, material: str) -> None:
    visual = ET.SubElement(link, "visual", name=name)
    _origin(visual, xyz)
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, shape, {k: _vec(v) if isinstance(v, tuple) else _num(v)
                                    for k, v in size.items()})
    ET.SubElement(visual, "material", name=material)


def _link(robot: ET.Element, name: str, mass=None, com=(0.0, 0.0), principal=None) -> ET.Element:
    link = ET.SubElement(robot, "link", name=name)
    if mass is not None:
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial, (com[0], 0.0, com[1]))
        ET.SubElement(inertial, "mass", value=_num(mass))
        ixx, iyy, izz = principal
        ET.SubElement(inertial, "inertia", ixx=_num(ixx), ixy="0", ixz="0", iyy=_num(iyy),
                      iyz="0", izz=_num(izz))
    return link


def _joint(robot, name, kind, parent, child, xyz=(0.0, 0.0, 0.0), axis=None, limits=None,
           effort=0.0):
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    _origin(joint, xyz)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=_vec(axis))
    if limits is not None:
        ET.SubElement(joint, "limit", lower=_num(limits[0]), upper=_num(limits[1]),
                      effort=_num(effort), velocity=_num(VELOCITY_LIMIT_RADPS))


def urdf_element(participant: Participant,
                 body_factors: Mapping[str, Mapping[str, float]] | None = None) -> ET.Element:
    """The ``<robot>`` element of a participant's gait model; ``body_factors`` scale its
    segments' lengths, masses and inertias (:func:`~pinid.anthropometry.scaled_body`)."""
    check_name("name", participant.name)  # XML cannot hold control characters
    height = participant.height_m
    if body_factors is None:
        segments, foot = participant.segments(), participant.foot_geometry()
    else:
        segments, foot = scaled_body(participant, body_factors)
    robot = ET.Element("robot", name=participant.name)
    for material, rgba in _COLOURS.items():
        ET.SubElement(ET.SubElement(robot, "material", name=material), "color", rgba=_vec(rgba))

    # Root: massless links carrying the planar floating base.
    _link(robot, "ground")
    _link(robot, "pelvis_x_link")
    _link(robot, "pelvis_z_link")
    _joint(robot, "pelvis_x", "prismatic", "ground", "pelvis_x_link", axis=(1, 0, 0),
           limits=PELVIS_X_RANGE_M)
    _joint(robot, "pelvis_z", "prismatic", "pelvis_x_link", "pelvis_z_link", axis=(0, 0, 1),
           limits=PELVIS_Z_RANGE_M)

    trunk = segments["trunk"]
    link = _link(robot, HAT_LINK, trunk.mass_kg, trunk.com_m, trunk.inertia_kgm2)
    _visual(link, "trunk", "box", {"size": (0.11 * height, 0.17 * height, trunk.length_m)},
            (0.0, 0.0, trunk.length_m / 2), "trunk")
    _visual(link, "head", "sphere", {"radius": 0.062 * height},
            (0.0, 0.0, trunk.length_m + 0.075 * height), "skin")
    _joint(robot, "trunk", "revolute", "pelvis_z_link", HAT_LINK,
           axis=(0, JOINT_AXIS_Y["trunk"], 0), limits=JOINT_LIMITS_RAD["trunk"])
    _link(robot, PELVIS_FRAME)
    _joint(robot, f"{PELVIS_FRAME}_fixed", "fixed", HAT_LINK, PELVIS_FRAME)
    # urdfdom orders a link's children by joint name, and Pinocchio numbers joints depth first,
    # so "l_hip" would precede "r_hip". The left leg hangs from a massless mount on a fixed joint
    # whose name sorts after "r_hip"; this keeps q in the documented order (right leg first).
    _link(robot, LEFT_LEG_MOUNT)
    _joint(robot, "trunk_to_left_leg", "fixed", HAT_LINK, LEFT_LEG_MOUNT)

    thigh, shank, foot_segment = segments["thigh"], segments["shank"], segments["foot"]
    for side in SIDES:
        y = (-0.05 if side == "r" else 0.05) * height  # visual offset only: the model is planar
        link = _link(robot, f"{side}_thigh", thigh.mass_kg, thigh.com_m, thigh.inertia_kgm2)
        _visual(link, f"{side}_thigh", "cylinder",
                {"radius": 0.034 * height, "length": thigh.length_m},
                (0.0, y, -thigh.length_m / 2), side)
        _joint(robot, f"{side}_hip", "revolute", HAT_LINK if side == "r" else LEFT_LEG_MOUNT,
               f"{side}_thigh",
               axis=(0, JOINT_AXIS_Y["hip"], 0), limits=JOINT_LIMITS_RAD["hip"],
               effort=EFFORT_LIMIT_NM)
        link = _link(robot, f"{side}_shank", shank.mass_kg, shank.com_m, shank.inertia_kgm2)
        _visual(link, f"{side}_shank", "cylinder",
                {"radius": 0.025 * height, "length": shank.length_m},
                (0.0, y, -shank.length_m / 2), side)
        _joint(robot, f"{side}_knee", "revolute", f"{side}_thigh", f"{side}_shank",
               xyz=(0.0, 0.0, -thigh.length_m), axis=(0, JOINT_AXIS_Y["knee"], 0),
               limits=JOINT_LIMITS_RAD["knee"], effort=EFFORT_LIMIT_NM)
        link = _link(robot, f"{side}_foot", foot_segment.mass_kg, foot_segment.com_m,
                     foot_segment.inertia_kgm2)
        foot_length = foot.toe_x_m - foot.heel_x_m
        _visual(link, f"{side}_foot", "box",
                {"size": (foot_length, 0.05 * height, foot.ankle_height_m)},
                ((foot.toe_x_m + foot.heel_x_m) / 2, y, -foot.ankle_height_m / 2), side)
        _joint(robot, f"{side}_ankle", "revolute", f"{side}_shank", f"{side}_foot",
               xyz=(0.0, 0.0, -shank.length_m), axis=(0, JOINT_AXIS_Y["ankle"], 0),
               limits=JOINT_LIMITS_RAD["ankle"], effort=EFFORT_LIMIT_NM)
        for point, (x, z) in (("heel", foot.heel), ("toe", foot.toe)):
            _link(robot, f"{side}_{point}")
            _joint(robot, f"{side}_{point}_fixed", "fixed", f"{side}_foot", f"{side}_{point}",
                   xyz=(x, 0.0, z))
    return robot


def urdf_string(participant: Participant,
                body_factors: Mapping[str, Mapping[str, float]] | None = None) -> str:
    """The URDF XML text of a participant's gait model (deterministic); ``body_factors`` as
    :func:`urdf_element`'s."""
    robot = urdf_element(participant, body_factors)
    ET.indent(robot, space="  ")
    body = ET.tostring(robot, encoding="unicode")
    return f'<?xml version="1.0" encoding="utf-8"?>\n{body}\n'


def write_urdf(participant: Participant, path: str | os.PathLike) -> Path:
    """Write the participant's URDF to ``path`` atomically and return the path."""
    path = check_output_file(path, "path")
    return write_text_atomic(path, urdf_string(participant))


def write_table1_urdfs(out_dir: str | os.PathLike) -> list[Path]:
    """Write ``<name>.urdf`` for the nine Table-1 participants into ``out_dir``."""
    check_output_folder(out_dir, "out_dir")
    return [write_urdf(p, Path(out_dir) / f"{name}.urdf") for name, p in TABLE1.items()]
