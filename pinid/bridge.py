"""Pinocchio dynamics as CasADi Functions (the Pinocchio-CasADi bridge).

The PyPI ``pin`` wheel has no ``pinocchio.casadi``; the compiled extension ``pinid._bridge`` builds
the Pinocchio model of a URDF, casts it to ``casadi.SX``, runs the algorithms symbolically and
returns each result as a serialized ``casadi.Function``. No CasADi or Pinocchio object crosses the
binding boundary, and the extension uses the very ``libcasadi`` and ``libpinocchio_*`` that
Python's ``casadi`` and ``pinocchio`` load (both are imported here before the extension).

Conventions (Pinocchio's): world frame fixed, gravity -z; ``q`` has ``nq`` entries, ``v``, ``a``
and ``tau`` have ``nv``. Frame quantities are matrices with one column per requested frame, in
the order of ``frames``. Velocities are in the LOCAL_WORLD_ALIGNED sense: the velocity of the
frame origin and the angular velocity, both expressed in world axes. The "planar" Functions
restrict them to the sagittal x-z plane: rows (x, z, pitch) and (vx, vz, omega_y), where pitch is
the rotation about world +y, ``atan2(R[0,2] - R[2,0], R[0,0] + R[2,2])`` in (-pi, pi] (exact for
rotations about y).

Functions of :class:`ModelFunctions` (inputs -> outputs, shapes):

- ``aba(q, v, tau) -> a`` (nv): forward dynamics, articulated-body algorithm.
- ``rnea(q, v, a) -> tau`` (nv): inverse dynamics, recursive Newton-Euler.
- ``crba(q) -> M`` (nv x nv): joint-space mass matrix, symmetric (both triangles filled).
- ``frame_translation(q) -> p`` (3 x nf): frame origins in world coordinates.
- ``frame_rotation(q) -> R`` (3 x 3nf): world rotations, frame k in columns 3k..3k+2.
- ``frame_planar_pose(q) -> pose`` (3 x nf): rows x, z, pitch.
- ``frame_velocity(q, v) -> velocity`` (6 x nf): rows linear (3) then angular (3), world axes.
- ``frame_planar_velocity(q, v) -> velocity`` (3 x nf): rows vx, vz, omega_y.
- ``com(q) -> com`` (3): centre of mass in world coordinates.
- ``com_velocity(q, v) -> vcom`` (3): its velocity.
- ``kinetic_energy(q, v) -> T`` and ``potential_energy(q) -> V`` (scalars, J; V = -m g . com).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio  # noqa: F401  (loads libpinocchio_* before the extension)

from pinid import _bridge

from .errors import PinidError
from .io.paths import read_input_text

__all__ = [
    "FUNCTION_NAMES",
    "BridgeError",
    "ModelFunctions",
    "URDFError",
    "UnknownFrameError",
    "build_functions",
    "model_info",
]

FUNCTION_NAMES = (
    "aba",
    "rnea",
    "crba",
    "frame_translation",
    "frame_rotation",
    "frame_planar_pose",
    "frame_velocity",
    "frame_planar_velocity",
    "com",
    "com_velocity",
    "kinetic_energy",
    "potential_energy",
)


class BridgeError(PinidError):
    """Base class of the errors raised by the bridge for bad input."""


class URDFError(BridgeError, ValueError):
    """The URDF is missing, unreadable or not a valid robot description."""


class UnknownFrameError(BridgeError, KeyError):
    """A requested frame is not in the model; ``available`` lists the model's frames."""

    def __init__(self, frame: str, available: Sequence[str]):
        self.frame = frame
        self.available = tuple(dict.fromkeys(available))  # a link and its joint may share a name
        super().__init__(frame)

    def __str__(self) -> str:
        return f"unknown frame {self.frame!r}; available frames: {', '.join(self.available)}"


@dataclass(frozen=True)
class ModelFunctions:
    """CasADi Functions of one URDF model and a chosen list of frames (see the module doc)."""

    name: str
    nq: int
    nv: int
    joint_names: tuple[str, ...]
    frame_names: tuple[str, ...]
    gravity: tuple[float, float, float]
    aba: ca.Function
    rnea: ca.Function
    crba: ca.Function
    frame_translation: ca.Function
    frame_rotation: ca.Function
    frame_planar_pose: ca.Function
    frame_velocity: ca.Function
    frame_planar_velocity: ca.Function
    com: ca.Function
    com_velocity: ca.Function
    kinetic_energy: ca.Function
    potential_energy: ca.Function

    def frame_index(self, frame: str) -> int:
        """Column of ``frame`` in the frame Functions' outputs."""
        try:
            return self.frame_names.index(frame)
        except ValueError:
            raise UnknownFrameError(frame, self.frame_names) from None


def _urdf_xml(urdf: str | os.PathLike) -> str:
    """The URDF text of a path or of an XML string."""
    if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
        return urdf
    if not isinstance(urdf, str | os.PathLike):
        raise URDFError(f"urdf: {type(urdf).__name__} is neither a path nor URDF text")
    try:
        return read_input_text(urdf, "urdf")
    except PinidError as error:
        raise URDFError(str(error)) from None


def _floats(element: ET.Element, attribute: str, count: int, where: str) -> list[float]:
    text = element.get(attribute, "0 0 0" if attribute == "xyz" else "")
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise URDFError(f"urdf: {where} {attribute}={text!r} is not {count} finite numbers")
    return values


def check_inertials(xml: str) -> None:
    """Raise :class:`URDFError` unless every ``<inertial>`` is physical.

    Pinocchio loads NaN and negative masses and non-positive-semidefinite inertias without a
    word, and the dynamics then hold NaN or accelerate the wrong way; so each link's mass must
    be finite and non-negative, its origin finite and its inertia matrix finite, symmetric by
    construction and positive semidefinite.
    """
    try:
        robot = ET.fromstring(xml)
    except ET.ParseError as error:
        raise URDFError(f"urdf: is not valid XML ({error})") from None
    for link in robot.iter("link"):
        where = f"link {link.get('name')!r}"
        for inertial in link.findall("inertial"):
            mass = inertial.find("mass")
            if mass is None:
                raise URDFError(f"urdf: {where} has an inertial without a mass")
            (value,) = _floats(mass, "value", 1, f"{where} mass")
            if value < 0:
                raise URDFError(f"urdf: {where} mass {value:g} kg is negative")
            origin = inertial.find("origin")
            if origin is not None:
                _floats(origin, "xyz", 3, f"{where} inertial origin")
            inertia = inertial.find("inertia")
            if inertia is None:
                continue
            names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            ixx, ixy, ixz, iyy, iyz, izz = (_floats(inertia, n, 1, f"{where} inertia")[0]
                                            for n in names)
            matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            if np.linalg.eigvalsh(matrix).min() < -1e-12 * max(1.0, np.abs(matrix).max()):
                raise URDFError(f"urdf: {where} inertia is not positive semidefinite")


def _info(xml: str) -> dict:
    check_inertials(xml)
    try:
        return _bridge.model_info(xml)
    except (ValueError, RuntimeError) as e:
        raise URDFError(f"urdf: {e}") from None


def model_info(urdf: str | os.PathLike) -> dict:
    """Name, nq, nv, joint names (without ``universe``), all frame names and gravity of a URDF."""
    return _info(_urdf_xml(urdf))


def build_functions(urdf: str | os.PathLike, frames: Sequence[str] = ()) -> ModelFunctions:
    """Build the CasADi Functions of the URDF model (a file path or the XML text itself).

    ``frames`` names the frames (links, joints or other URDF frames) whose kinematics the frame
    Functions return, one column each in this order. Raises :class:`URDFError` for an unreadable
    or invalid URDF and :class:`UnknownFrameError` for a frame the model lacks.
    """
    if isinstance(frames, str):
        frames = (frames,)
    frames = tuple(frames)
    xml = _urdf_xml(urdf)
    info = _info(xml)
    available = info["frame_names"]
    for frame in frames:
        if frame not in available:
            raise UnknownFrameError(frame, available)
    try:
        serialized = _bridge.build_functions(xml, list(frames))
    except (ValueError, RuntimeError) as e:
        raise URDFError(str(e)) from None
    functions = {name: ca.Function.deserialize(serialized[name]) for name in FUNCTION_NAMES}
    return ModelFunctions(
        name=info["name"],
        nq=int(info["nq"]),
        nv=int(info["nv"]),
        joint_names=tuple(info["joint_names"]),
        frame_names=frames,
        gravity=tuple(float(g) for g in info["gravity"]),
        **functions,
    )
