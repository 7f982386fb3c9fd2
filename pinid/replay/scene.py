"""The meshcat scene of a replay: the participant's URDF visuals, treadmill, force arrows.

Link placements come from Pinocchio's forward kinematics of the participant's
:class:`~pinid.model.GaitModel` (its URDF through pinid's bridge, the same kinematics the
identification uses). meshcat is imported only inside the functions that draw.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..conventions import CONTACT_FRAMES, GRAVITY_MPS2
from ..errors import InputError
from .sources import ReplaySource

if TYPE_CHECKING:
    import meshcat

    from ..model import GaitModel

DEFAULT_FPS = 50.0
"""Animation frame rate (frames per second of motion); three.js interpolates between frames."""

GRF_METRES_PER_BODY_WEIGHT = 1.0
GRF_HIDDEN_BELOW_BW = 0.02
"""Arrows of forces below 2 % of body weight are hidden (the smooth contact model is never 0)."""
GRF_MAX_BW = 2.0
"""Longer arrows are drawn at 2 body weights (2 m) so that they stay in the picture."""
BELT_STRIPE_SPACING_M = 0.25
BELT_LENGTH_M = 3.0
BELT_WIDTH_M = 0.6
BELT_THICKNESS_M = 0.03

GHOST_RGBA = (1.0, 0.62, 0.0, 0.45)
GHOST_BEHIND_M = 0.03
GRF_RGB = (0.10, 0.65, 0.20)
BELT_RGB = (0.22, 0.22, 0.24)
STRIPE_RGB = (0.92, 0.92, 0.88)
BACKGROUND_RGB = (0.96, 0.96, 0.96)

_FALLBACK_RGBA = (0.7, 0.7, 0.7, 1.0)

_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
"""Rotation by +90° about x: three.js cylinders run along y, URDF cylinders along z."""


def import_meshcat():
    """The ``meshcat`` package with its geometry and animation modules, imported on first use.

    Imported here, not at module load, so that ``import pinid.replay`` stays light; pyzmq >= 27
    warns on import through meshcat, hence the filter.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import meshcat
        import meshcat.animation
        import meshcat.geometry

    return meshcat


def meshcat_visualizer(**kwargs) -> meshcat.Visualizer:
    """``meshcat.Visualizer(**kwargs)`` (pyzmq's import warnings silenced)."""
    visualizer_class = import_meshcat().Visualizer
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return visualizer_class(**kwargs)


# --- URDF visuals ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Visual:
    link: str
    name: str
    geometry: Any  # a meshcat.geometry.Geometry
    rgba: tuple[float, float, float, float]
    origin: np.ndarray  # 4 × 4, link frame → visual (three.js geometry frame)


def _floats(text: str | None, default: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split()) if text else default


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _visual_geometry(shape: ET.Element, placement: np.ndarray):
    """(meshcat geometry, placement) of a URDF box/sphere/cylinder; None for other shapes."""
    mg = import_meshcat().geometry

    if shape.tag == "box":
        return mg.Box(list(_floats(shape.get("size"), (0.1, 0.1, 0.1)))), placement
    if shape.tag == "sphere":
        return mg.Sphere(float(shape.get("radius", 0.05))), placement
    if shape.tag == "cylinder":
        return (mg.Cylinder(float(shape.get("length", 0.1)), float(shape.get("radius", 0.05))),
                placement @ _Y_TO_Z)
    return None


def _visual_rgba(visual: ET.Element, materials: dict) -> tuple[float, ...]:
    material = visual.find("material")
    if material is None:
        return _FALLBACK_RGBA
    inline = material.find("color")
    return (_floats(inline.get("rgba"), _FALLBACK_RGBA) if inline is not None
            else materials.get(material.get("name"), _FALLBACK_RGBA))


def urdf_visuals(urdf: str) -> list[Visual]:
    """The visual elements of a URDF (box, cylinder, sphere; meshes are not supported)."""
    try:
        robot = ET.fromstring(urdf)
    except ET.ParseError as error:
        raise InputError("urdf", f"is not valid XML ({error})", "a URDF file") from None
    materials = {}
    for material in robot.findall("material"):
        colour = material.find("color")
        if colour is not None:
            materials[material.get("name")] = _floats(colour.get("rgba"), _FALLBACK_RGBA)
    visuals = []
    for link in robot.findall("link"):
        for index, visual in enumerate(link.findall("visual")):
            origin = visual.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, (0.0, 0.0, 0.0))
            rpy = _floats(origin.get("rpy") if origin is not None else None, (0.0, 0.0, 0.0))
            placement = np.eye(4)
            placement[:3, :3] = _rpy_matrix(*rpy)
            placement[:3, 3] = xyz
            shape = visual.find("geometry")
            shape = shape[0] if shape is not None and len(shape) else None
            if shape is None:
                continue
            drawn = _visual_geometry(shape, placement)
            if drawn is None:
                warnings.warn(f"replay: {shape.tag} visual of link {link.get('name')} skipped",
                              stacklevel=2)
                continue
            visuals.append(Visual(link.get("name"), visual.get("name") or f"visual{index}",
                                  drawn[0], tuple(_visual_rgba(visual, materials)), drawn[1]))
    return visuals


# --- kinematics -----------------------------------------------------------------------------


class LinkPlacements:
    """World placements of chosen links and the contact points along a motion.

    Pinocchio's frame kinematics of the model's URDF (through pinid's bridge), evaluated for
    all samples at once.
    """

    def __init__(self, model: GaitModel, links: Sequence[str]):
        from ..bridge import UnknownFrameError, build_functions

        self.links = tuple(links)
        try:
            self._functions = build_functions(model.urdf_xml, (*self.links, *CONTACT_FRAMES))
        except UnknownFrameError as error:
            raise InputError("urdf", f"has no frame {error.frame!r}",
                             "the pinid gait-model URDF") from None

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(link placements n × links × 4 × 4, contact points n × 4 × 3) at q (n × 9)."""
        q = np.atleast_2d(np.asarray(q, float))
        n, frames = len(q), len(self.links) + len(CONTACT_FRAMES)
        # Sample k is columns k·frames… of the translations and 3·k·frames… of the rotations.
        translation = np.array(self._functions.frame_translation.map(n)(q.T))
        rotation = np.array(self._functions.frame_rotation.map(n)(q.T))
        placements = np.zeros((n, frames, 4, 4))
        placements[..., :3, 3] = translation.reshape(3, n, frames).transpose(1, 2, 0)
        placements[..., :3, :3] = rotation.reshape(3, n, frames, 3).transpose(1, 2, 0, 3)
        placements[..., 3, 3] = 1.0
        nl = len(self.links)
        return placements[:, :nl], placements[:, nl:, :3, 3]


# --- helpers --------------------------------------------------------------------------------


def _hex(rgb: Sequence[float]) -> int:
    r, g, b = (max(0, min(255, round(255 * c))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def _translation(x: float, y: float, z: float) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = (x, y, z)
    return matrix


def _interp(t: np.ndarray, time_s: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of the columns of ``values`` at ``t`` (held at the ends)."""
    values = np.asarray(values, float)
    if values.ndim == 1:
        return np.interp(t, time_s, values)
    return np.column_stack([np.interp(t, time_s, values[:, j]) for j in range(values.shape[1])])


def belt_displacement(t: np.ndarray, belt_time_s: np.ndarray, belt_speed_mps: np.ndarray):
    """s(t) = ∫ v_belt dt from the first sample (trapezoidal), evaluated at ``t`` (m)."""
    speed = np.asarray(belt_speed_mps, float)
    steps = np.diff(belt_time_s) * (speed[1:] + speed[:-1]) / 2
    s = np.concatenate([[0.0], np.cumsum(steps)])
    return np.interp(t, belt_time_s, s, left=0.0, right=s[-1]) + np.where(
        t > belt_time_s[-1], (t - belt_time_s[-1]) * speed[-1], 0.0)


def stripe_offset_keys(frames: np.ndarray, s: np.ndarray, spacing: float):
    """Keyframes (frame, x offset) of the belt stripes moving at −ds/dt, wrapped to one spacing.

    The offset is −(s mod spacing). Where it wraps between two frames, two keys at the same
    fractional frame (the limits from the left and the right) keep the stripes from sliding back.
    """
    keys = []
    cells = np.floor(s / spacing)
    for k in range(len(frames)):
        if k > 0 and cells[k] != cells[k - 1] and abs(cells[k] - cells[k - 1]) == 1:
            edge = max(cells[k], cells[k - 1]) * spacing
            frac = (edge - s[k - 1]) / (s[k] - s[k - 1])
            f = frames[k - 1] + frac * (frames[k] - frames[k - 1])
            forward = cells[k] > cells[k - 1]
            keys.append((f, -spacing if forward else 0.0))
            keys.append((f, 0.0 if forward else -spacing))
        keys.append((frames[k], -(s[k] - cells[k] * spacing)))
    return keys


def _arrow_rotation(fx: float, fz: float) -> np.ndarray:
    """Rotation taking local +y (the arrow's axis) to the direction (fx, 0, fz)."""
    phi = math.atan2(fx, fz)  # rotation about +y maps +z to (sin φ, 0, cos φ)
    c, s = math.cos(phi), math.sin(phi)
    ry = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])
    return ry @ _Y_TO_Z


def check_speed(speed: float) -> float:
    """The playback speed as a float in 0.01 … 100 (1 = real time)."""
    try:
        speed = float(speed)
    except (TypeError, ValueError):
        raise InputError("speed", f"{speed!r} is not a number", "0.01 to 100") from None
    if not (0.01 <= speed <= 100.0):
        raise InputError("speed", f"{speed:g} is out of range", "0.01 to 100")
    return speed


# --- drawing --------------------------------------------------------------------------------


@dataclass(frozen=True)
class SceneInfo:
    """What :func:`build_scene` drew: for reports, the CLI and tests."""

    duration_s: float
    frames: int
    fps: float
    speed: float
    ghost: bool
    grf: str | None  # origin of the force arrows, None when omitted
    camera_distance_m: float


def _set_view(vis: meshcat.Visualizer, root, height_m: float, x_centre: float) -> float:
    """Light background, no grid or axes, side camera on the walker; returns its distance (m)."""
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", list(BACKGROUND_RGB))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_RGB))
    # Side camera: meshcat's camera sits in /Cameras/default/rotated (rotated +90° about x, so
    # its local (0, 0, d) is world (0, −d, 0)) and looks at the world origin; the scene root is
    # shifted so that the walker's middle is there.
    distance = 0.95 * height_m
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 0.0, distance])
    root.set_transform(_translation(-x_centre, 0.0, -0.5 * height_m))
    return distance


def _draw_body(node, visuals: Sequence[Visual], alpha_override: float | None = None,
               colour_override: Sequence[float] | None = None) -> None:
    mg = import_meshcat().geometry

    for v in visuals:
        rgba = v.rgba if colour_override is None else colour_override
        opacity = rgba[3] if alpha_override is None else alpha_override
        material = mg.MeshLambertMaterial(color=_hex(rgba), opacity=float(opacity),
                                          transparent=opacity < 1.0, depthWrite=opacity >= 1.0)
        node[v.link][v.name].set_object(v.geometry, material)
        node[v.link][v.name].set_transform(v.origin)


def _draw_treadmill(belt, x_centre: float) -> None:
    """Dark belt (top surface at z = 0), light stripes wrapping its top and sides."""
    mg = import_meshcat().geometry

    belt.set_transform(_translation(x_centre, 0.0, 0.0))
    belt["belt"].set_object(
        mg.Box([BELT_LENGTH_M, BELT_WIDTH_M, BELT_THICKNESS_M]),
        mg.MeshLambertMaterial(color=_hex(BELT_RGB)))
    belt["belt"].set_transform(_translation(0.0, 0.0, -BELT_THICKNESS_M / 2))
    stripe = mg.Box([0.04, BELT_WIDTH_M + 0.004, BELT_THICKNESS_M + 0.004])
    stripe_material = mg.MeshLambertMaterial(color=_hex(STRIPE_RGB))
    n_stripes = int(round(BELT_LENGTH_M / BELT_STRIPE_SPACING_M))
    for i in range(n_stripes):
        x = -BELT_LENGTH_M / 2 + (i + 1) * BELT_STRIPE_SPACING_M
        belt["stripes"][f"s{i:02d}"].set_object(stripe, stripe_material)
        belt["stripes"][f"s{i:02d}"].set_transform(
            _translation(x, 0.0, -BELT_THICKNESS_M / 2))


def _draw_arrows(root) -> None:
    mg = import_meshcat().geometry

    arrow_material = mg.MeshLambertMaterial(color=_hex(GRF_RGB))
    for frame in CONTACT_FRAMES:
        arrow = root["grf"][frame]
        arrow["shaft"].set_object(mg.Cylinder(0.9, 0.008), arrow_material)
        arrow["shaft"].set_transform(_translation(0.0, 0.45, 0.0))
        arrow["head"].set_object(mg.Cylinder(0.1, radiusTop=0.0, radiusBottom=0.022),
                                 arrow_material)
        arrow["head"].set_transform(_translation(0.0, 0.95, 0.0))


def _arrow_keys(frame, forces: np.ndarray, contacts: np.ndarray, weight_n: float) -> None:
    """One frame's arrows: along each force, 1 m per body weight, hidden below 2 %."""
    for j, name in enumerate(CONTACT_FRAMES):
        fx, fz = forces[2 * j], forces[2 * j + 1]
        body_weights = min(math.hypot(fx, fz) / weight_n, GRF_MAX_BW)
        matrix = _arrow_rotation(fx, fz) if body_weights > 0 else _Y_TO_Z.copy()
        matrix[:3, 3] = contacts[j]
        node = frame[f"pinid/grf/{name}"]
        node.set_transform(matrix)
        length = GRF_METRES_PER_BODY_WEIGHT * body_weights
        scale = ([1.0, length, 1.0] if body_weights >= GRF_HIDDEN_BELOW_BW
                 else [1e-4, 1e-4, 1e-4])
        node.set_property("scale", "vector3", scale)


def build_scene(vis: meshcat.Visualizer, source: ReplaySource, speed: float = 1.0,
                fps: float = DEFAULT_FPS, loop: bool = True) -> SceneInfo:
    """Draw ``source`` into ``vis`` and set its animation (real time × ``speed``)."""
    speed = check_speed(speed)
    if not (1.0 <= fps <= 240.0):
        raise InputError("fps", f"{fps:g} is out of range", "1 to 240")
    motion = source.motion
    t0, t1 = float(motion.time_s[0]), float(motion.time_s[-1])
    n_frames = max(2, int(math.floor((t1 - t0) * fps + 1e-9)) + 1)
    t = t0 + np.arange(n_frames) / fps
    frames = np.arange(n_frames, dtype=float)
    visuals = urdf_visuals(source.urdf)
    links = sorted({v.link for v in visuals})
    kinematics = LinkPlacements(source.model, links)

    q = _interp(t, motion.time_s, motion.q)
    placements, contacts = kinematics(q)
    x_centre = float(np.mean(q[:, 0]))
    root = vis["pinid"]
    distance = _set_view(vis, root, source.participant.height_m, x_centre)
    _draw_body(root["model"], visuals)
    ghost = None
    if source.ghost is not None:
        # Drawn slightly behind the model (+y, away from the camera; y is visual only in this
        # planar model) so that where the motions agree the opaque model stays in front.
        root["ghost_offset"].set_transform(_translation(0.0, GHOST_BEHIND_M, 0.0))
        _draw_body(root["ghost_offset"]["ghost"], visuals, GHOST_RGBA[3], GHOST_RGBA)
        ghost, _ = kinematics(_interp(t, source.ghost.time_s, source.ghost.q))
    _draw_treadmill(root["treadmill"], x_centre)
    grf = source.grf
    forces = None
    if grf is not None:
        _draw_arrows(root)
        forces = _interp(t, grf.time_s, grf.forces)

    animation = import_meshcat().animation.Animation(
        default_framerate=fps * speed)
    s = belt_displacement(t, source.belt_time_s, source.belt_speed_mps)
    for f, offset in stripe_offset_keys(frames, s, BELT_STRIPE_SPACING_M):
        animation.at_frame(vis, f)["pinid/treadmill/stripes"].set_transform(
            _translation(offset, 0.0, 0.0))
    weight = source.participant.mass_kg * GRAVITY_MPS2
    for k in range(n_frames):
        frame = animation.at_frame(vis, float(frames[k]))
        for link, placement in zip(links, placements[k], strict=True):
            frame[f"pinid/model/{link}"].set_transform(placement)
        if ghost is not None:
            for link, placement in zip(links, ghost[k], strict=True):
                frame[f"pinid/ghost_offset/ghost/{link}"].set_transform(placement)
        if forces is not None:
            _arrow_keys(frame, forces[k], contacts[k], weight)
    vis.set_animation(animation, play=True, repetitions=10**6 if loop else 1)
    return SceneInfo(duration_s=t1 - t0, frames=n_frames, fps=fps, speed=speed,
                     ghost=ghost is not None, grf=None if grf is None else grf.origin,
                     camera_distance_m=distance)
