"""Browser replay of walking motions with meshcat: offline HTML and a live viewer.

A **trial** replays its measured motion. An **identification result** replays the identified
motion with the measured motion of its trial as a translucent amber ghost in the same scene, so
the fit can be judged by eye. The scene (see :func:`build_scene`):

* the participant's URDF visual geometry (boxes, cylinders, spheres; materials ``r`` red-ish,
  ``l`` blue-ish, ``trunk``, ``skin``), placed by Pinocchio's forward kinematics;
* a treadmill belt whose cross stripes move at −v_belt(t) (the integrated recorded belt speed);
* ground reaction force arrows (green) at the heel and toe points, 1 m per body weight (hidden
  below 2 %, capped at 2 body weights), when forces are available (see
  :func:`load_replay_source` for where they come from);
* a side camera looking along +y at the walker (walking direction to the right), light
  background, meshcat's grid and axes hidden;
* a meshcat animation at real time (``speed`` scales playback by scaling the clip's frame rate,
  so with ``speed`` ≠ 1 meshcat's time scrubber reads playback seconds, i.e. motion seconds /
  speed), with meshcat's controls (Open Controls → Animations: play, pause, reset, time
  scrubber, timeScale); the animation loops.

``replay_html`` writes meshcat's ``static_html()``: one self-contained file (meshcat's viewer
JavaScript inlined, every scene command a ``data:`` URL, no network, no server). The scene tree
for it is recorded in process by meshcat's own server code (no subprocess, no port). The HTML
also understands a URL fragment ``#t=SECONDS``: open ``replay.html#t=2.5`` to start paused at
2.5 s after the start of the motion (handy for figures; the tests use it to seek).

``serve`` starts meshcat's ZeroMQ/web server as a child process bound to 127.0.0.1 only (meshcat
0.3.2's own server listens on all interfaces for HTTP, so pinid runs it through a small wrapper,
:mod:`pinid._meshcat_server`), prints the URL and terminates that process on exit or Ctrl-C
(meshcat 0.3.2's ``Visualizer.close()`` raises, so it is not used).
"""

from __future__ import annotations

import atexit
import math
import os
import signal
import subprocess
import sys
import threading
import time
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .anthropometry import Participant
from .conventions import CONTACT_FRAMES, GRAVITY_MPS2
from .errors import InputError, PinidError
from .io.atomic import write_text_atomic
from .io.jsonfile import read_json
from .urdf import urdf_string

with warnings.catch_warnings():  # pyzmq >= 27 warns on import through meshcat
    warnings.simplefilter("ignore")
    import meshcat
    import meshcat.geometry as mg
    import umsgpack
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

RESULT_FORMAT = "pinid-identification-result"
RESULT_VERSION = 1
TRIAL_FORMAT = "pinid-trial"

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


# --------------------------------------------------------------------------------------------
# What to replay
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Motion:
    """A sampled motion: time (s, increasing) and q (n × 9, model order)."""

    time_s: np.ndarray
    q: np.ndarray


@dataclass(frozen=True)
class ForceSeries:
    """Ground reaction forces (N) at the contact points, layout of :data:`GRF_COLUMNS`."""

    time_s: np.ndarray
    forces: np.ndarray  # n × 8
    origin: str  # where they come from, for the report ("trial truth.grf", "result", ...)


GRF_COLUMNS: tuple[str, ...] = tuple(
    f"F{axis}_{frame}" for frame in CONTACT_FRAMES for axis in ("x", "z"))
"""Fx_r_heel, Fz_r_heel, Fx_r_toe, Fz_r_toe, Fx_l_heel, Fz_l_heel, Fx_l_toe, Fz_l_toe."""


@dataclass(frozen=True)
class ReplaySource:
    """Everything a replay shows: the main motion, an optional ghost, belt speed, forces."""

    participant: Participant
    urdf: str  # URDF XML text
    motion: Motion
    belt_time_s: np.ndarray
    belt_speed_mps: np.ndarray
    ghost: Motion | None = None
    grf: ForceSeries | None = None
    title: str = "pinid replay"
    kind: str = "trial"  # "trial" or "result"


def _series(field: str, data: Any, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(time_s, values n × width) from ``{"time_s": [...], <values>: [[...], ...]}``."""
    if not isinstance(data, dict):
        raise InputError(field, "is missing or not an object", "time_s and values")
    key = "q" if "q" in data else "forces"
    try:
        time_s = np.asarray(data["time_s"], float)
        values = np.asarray(data[key], float)
    except KeyError as error:
        raise InputError(f"{field}.{error.args[0]}", "is missing", "a list") from None
    except (TypeError, ValueError):
        raise InputError(field, "holds non-numbers or ragged rows", "numbers") from None
    if time_s.ndim != 1 or len(time_s) < 2:
        raise InputError(f"{field}.time_s", f"has {time_s.size} samples", "at least 2 samples")
    if values.shape != (len(time_s), width):
        raise InputError(f"{field}.{key}", f"has shape {values.shape}",
                         f"shape ({len(time_s)}, {width})")
    if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(values))):
        raise InputError(field, "has non-finite values", "finite numbers")
    if np.any(np.diff(time_s) <= 0):
        raise InputError(f"{field}.time_s", "is not strictly increasing", "increasing times")
    return time_s, values


def _trial_grf(trial) -> ForceSeries | None:
    grf = (trial.truth or {}).get("grf") if isinstance(trial.truth, dict) else None
    if grf is None:
        return None
    time_s, forces = _series("truth.grf", grf, len(GRF_COLUMNS))
    return ForceSeries(time_s, forces, "trial truth.grf")


def _source_from_trial(trial) -> ReplaySource:
    return ReplaySource(
        participant=trial.participant, urdf=urdf_string(trial.participant),
        motion=Motion(np.asarray(trial.time_s, float), np.asarray(trial.q, float)),
        belt_time_s=np.asarray(trial.time_s, float),
        belt_speed_mps=np.asarray(trial.belt_speed_mps, float),
        grf=_trial_grf(trial), title=f"pinid replay: trial {trial.name}", kind="trial")


def _resolve(base: Path, value: Any, field: str) -> Path:
    if not isinstance(value, str | os.PathLike) or not str(value):
        raise InputError(field, "is missing from the result file", "a path")
    path = Path(value)
    return path if path.is_absolute() else base / path


def _source_from_result(data: dict, base_dir: Path, name: str) -> ReplaySource:
    from .trial import load_trial

    if data.get("version") != RESULT_VERSION:
        raise InputError("version", f"{data.get('version')!r} is unsupported",
                         str(RESULT_VERSION))
    trial_path = _resolve(base_dir, data.get("trial_file"), "trial_file")
    if not trial_path.is_file():
        raise InputError("trial_file", f"{trial_path} does not exist", "the result's trial file")
    trial = load_trial(trial_path)
    participant = (Participant.from_dict(data["participant"]) if data.get("participant")
                   else trial.participant)
    urdf = urdf_string(participant)
    best = data.get("best")
    if not isinstance(best, dict):
        raise InputError("best", "is missing", "an object with the identified trajectory")
    time_s, q = _series("best.trajectory", best.get("trajectory"), 9)
    belt_t, belt_v = np.asarray(trial.time_s, float), np.asarray(trial.belt_speed_mps, float)
    if best.get("grf") is not None:
        grf_t, forces = _series("best.grf", best["grf"], len(GRF_COLUMNS))
        grf = ForceSeries(grf_t, forces, "result best.grf")
    else:
        contact = _contact_parameters(data.get("contact"))
        forces = model_grf(urdf, Motion(time_s, q), np.interp(time_s, belt_t, belt_v), contact)
        grf = ForceSeries(time_s, forces, "contact model on the identified motion")
    return ReplaySource(
        participant=participant, urdf=urdf, motion=Motion(time_s, q),
        belt_time_s=belt_t, belt_speed_mps=belt_v,
        ghost=Motion(np.asarray(trial.time_s, float), np.asarray(trial.q, float)),
        grf=grf, title=f"pinid replay: identification {name} (ghost: measured)", kind="result")


def _contact_parameters(data: Any):
    from .contact import ContactParameters

    if data is None:
        return ContactParameters()
    if not isinstance(data, dict):
        raise InputError("contact", "is not an object", "ContactParameters fields")
    try:
        return ContactParameters(**data)
    except TypeError as error:
        raise InputError("contact", str(error), "ContactParameters fields") from None


def model_grf(urdf: str, motion: Motion, belt_speed_mps: np.ndarray, contact=None) -> np.ndarray:
    """Contact-model forces (n × 8, :data:`GRF_COLUMNS`) along a model motion (N).

    Velocities are backward differences, as in the backward-Euler collocation, so along an
    identified trajectory these are (to that discretisation) the forces the model applied. Do
    not use this on measured angles: the penetration of noisy kinematics is meaningless.
    """
    from .contact import contact_force

    kin = Kinematics(urdf, ())
    points = np.array([kin.placements(qk)[1] for qk in motion.q])  # n × 4 × 3
    dt = np.diff(motion.time_s)[:, None, None]
    velocity = np.diff(points, axis=0) / dt
    velocity = np.concatenate([velocity[:1], velocity], axis=0)
    belt = np.repeat(np.asarray(belt_speed_mps, float)[:, None], len(CONTACT_FRAMES), axis=1)
    fx, fz = contact_force(points[..., 2], velocity[..., 2], velocity[..., 0], belt,
                           contact or _contact_parameters(None))
    forces = np.empty((len(motion.time_s), len(GRF_COLUMNS)))
    forces[:, 0::2] = np.asarray(fx, float).reshape(belt.shape)
    forces[:, 1::2] = np.asarray(fz, float).reshape(belt.shape)
    return forces


def load_replay_source(source: Any, base_dir: str | os.PathLike | None = None) -> ReplaySource:
    """What to replay, from a trial/result file path, a ``Trial``, a result dict or a source.

    Ground reaction forces come from the result's ``best.grf`` (else the contact model along the
    identified motion, :func:`model_grf`, with the result's ``contact`` parameters or the
    defaults) or, for a trial, from ``truth.grf``; a trial without stored forces gets no arrows
    (the contact model on measured angles would be meaningless).
    ``base_dir`` resolves relative paths of a result dict (default: the current folder).
    """
    from .trial import Trial, trial_from_dict

    if isinstance(source, ReplaySource):
        return source
    if isinstance(source, Trial):
        return _source_from_trial(source)
    if isinstance(source, dict):
        if source.get("format") == RESULT_FORMAT:
            return _source_from_result(source, Path(base_dir or "."), "result")
        return _source_from_trial(trial_from_dict(source))
    if not isinstance(source, str | os.PathLike):
        raise InputError("source", f"{type(source).__name__} cannot be replayed",
                         "a trial or result file, a Trial or a result dict")
    path = Path(source)
    data = read_json(path, "path")  # a regular file (never blocks on a pipe), strict JSON
    kind = data.get("format") if isinstance(data, dict) else None
    if kind == RESULT_FORMAT:
        return _source_from_result(data, path.parent, path.stem)
    if kind == TRIAL_FORMAT:
        return _source_from_trial(trial_from_dict(data, source=path.name))
    raise InputError("format", f"{path} is neither a pinid trial nor an identification result",
                     f'"{TRIAL_FORMAT}" or "{RESULT_FORMAT}"')


# --------------------------------------------------------------------------------------------
# Geometry and kinematics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Visual:
    link: str
    name: str
    geometry: mg.Geometry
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


_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
"""Rotation by +90° about x: three.js cylinders run along y, URDF cylinders along z."""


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
            if shape.tag == "box":
                geometry = mg.Box(list(_floats(shape.get("size"), (0.1, 0.1, 0.1))))
            elif shape.tag == "sphere":
                geometry = mg.Sphere(float(shape.get("radius", 0.05)))
            elif shape.tag == "cylinder":
                geometry = mg.Cylinder(float(shape.get("length", 0.1)),
                                       float(shape.get("radius", 0.05)))
                placement = placement @ _Y_TO_Z
            else:
                warnings.warn(f"replay: {shape.tag} visual of link {link.get('name')} skipped",
                              stacklevel=2)
                continue
            material = visual.find("material")
            rgba = _FALLBACK_RGBA
            if material is not None:
                inline = material.find("color")
                rgba = (_floats(inline.get("rgba"), _FALLBACK_RGBA) if inline is not None
                        else materials.get(material.get("name"), _FALLBACK_RGBA))
            visuals.append(Visual(link.get("name"), visual.get("name") or f"visual{index}",
                                  geometry, tuple(rgba), placement))
    return visuals


class Kinematics:
    """Pinocchio forward kinematics of the URDF: link and contact-frame placements."""

    def __init__(self, urdf: str, links: Sequence[str]):
        import pinocchio as pin

        self._pin = pin
        try:
            self.model = pin.buildModelFromXML(urdf)
        except Exception as error:  # noqa: BLE001 - pinocchio raises plain RuntimeError/ValueError
            raise InputError("urdf", f"Pinocchio cannot read it ({error})", "a URDF") from None
        if self.model.nq != 9:
            raise InputError("urdf", f"has nq = {self.model.nq}", "the 9-coordinate gait model")
        self.data = self.model.createData()
        self.links = tuple(links)
        self._link_ids = [self._frame(name) for name in self.links]
        self._contact_ids = [self._frame(name) for name in CONTACT_FRAMES]

    def _frame(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise InputError("urdf", f"has no frame {name!r}", "the pinid gait-model URDF")
        return self.model.getFrameId(name)

    def placements(self, q: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """(4 × 4 world placement of each link, contact points 4 × 3) at configuration q."""
        self._pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        links = [self.data.oMf[i].homogeneous.copy() for i in self._link_ids]
        contacts = np.array([self.data.oMf[i].translation for i in self._contact_ids])
        return links, contacts


# --------------------------------------------------------------------------------------------
# Scene
# --------------------------------------------------------------------------------------------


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


def build_scene(vis: meshcat.Visualizer, source: ReplaySource, speed: float = 1.0,
                fps: float = DEFAULT_FPS, loop: bool = True) -> SceneInfo:
    """Draw ``source`` into ``vis`` and set its animation (real time × ``speed``)."""
    speed = _check_speed(speed)
    if not (1.0 <= fps <= 240.0):
        raise InputError("fps", f"{fps:g} is out of range", "1 to 240")
    motion = source.motion
    t0, t1 = float(motion.time_s[0]), float(motion.time_s[-1])
    n_frames = max(2, int(math.floor((t1 - t0) * fps + 1e-9)) + 1)
    t = t0 + np.arange(n_frames) / fps
    frames = np.arange(n_frames, dtype=float)
    height = source.participant.height_m
    visuals = urdf_visuals(source.urdf)
    links = sorted({v.link for v in visuals})
    kin = Kinematics(source.urdf, links)

    q = _interp(t, motion.time_s, motion.q)
    x_centre = float(np.mean(q[:, 0]))
    z_centre = 0.5 * height
    root = vis["pinid"]
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", list(BACKGROUND_RGB))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_RGB))
    # Side camera: meshcat's camera sits in /Cameras/default/rotated (rotated +90° about x, so
    # its local (0, 0, d) is world (0, −d, 0)) and looks at the world origin; the scene root is
    # shifted so that the walker's middle is there.
    distance = 0.95 * height
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 0.0, distance])
    root.set_transform(_translation(-x_centre, 0.0, -z_centre))

    def draw_body(node, alpha_override: float | None, colour_override=None):
        for v in visuals:
            rgba = v.rgba if colour_override is None else colour_override
            opacity = rgba[3] if alpha_override is None else alpha_override
            material = mg.MeshLambertMaterial(color=_hex(rgba), opacity=float(opacity),
                                              transparent=opacity < 1.0,
                                              depthWrite=opacity >= 1.0)
            node[v.link][v.name].set_object(v.geometry, material)
            node[v.link][v.name].set_transform(v.origin)

    draw_body(root["model"], None)
    has_ghost = source.ghost is not None
    if has_ghost:
        # Drawn slightly behind the model (+y, away from the camera; y is visual only in this
        # planar model) so that where the motions agree the opaque model stays in front.
        root["ghost_offset"].set_transform(_translation(0.0, GHOST_BEHIND_M, 0.0))
        draw_body(root["ghost_offset"]["ghost"], GHOST_RGBA[3], GHOST_RGBA)

    # Treadmill: dark belt (top surface at z = 0), light stripes wrapping its top and sides.
    belt = root["treadmill"]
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

    grf = source.grf
    weight = source.participant.mass_kg * GRAVITY_MPS2
    if grf is not None:
        arrow_material = mg.MeshLambertMaterial(color=_hex(GRF_RGB))
        for frame in CONTACT_FRAMES:
            arrow = root["grf"][frame]
            arrow["shaft"].set_object(mg.Cylinder(0.9, 0.008), arrow_material)
            arrow["shaft"].set_transform(_translation(0.0, 0.45, 0.0))
            arrow["head"].set_object(mg.Cylinder(0.1, radiusTop=0.0, radiusBottom=0.022),
                                     arrow_material)
            arrow["head"].set_transform(_translation(0.0, 0.95, 0.0))

    animation = Animation(default_framerate=fps * speed)
    s = belt_displacement(t, source.belt_time_s, source.belt_speed_mps)
    stripes_path = "pinid/treadmill/stripes"
    for f, offset in stripe_offset_keys(frames, s, BELT_STRIPE_SPACING_M):
        animation.at_frame(vis, f)[stripes_path].set_transform(_translation(offset, 0.0, 0.0))
    ghost_q = _interp(t, source.ghost.time_s, source.ghost.q) if has_ghost else None
    forces = _interp(t, grf.time_s, grf.forces) if grf is not None else None
    for k in range(n_frames):
        frame = animation.at_frame(vis, float(frames[k]))
        placements, contacts = kin.placements(q[k])
        for link, placement in zip(links, placements, strict=True):
            frame[f"pinid/model/{link}"].set_transform(placement)
        if ghost_q is not None:
            ghost_placements, _ = kin.placements(ghost_q[k])
            for link, placement in zip(links, ghost_placements, strict=True):
                frame[f"pinid/ghost_offset/ghost/{link}"].set_transform(placement)
        if forces is not None:
            for j, name in enumerate(CONTACT_FRAMES):
                fx, fz = forces[k, 2 * j], forces[k, 2 * j + 1]
                body_weights = min(math.hypot(fx, fz) / weight, GRF_MAX_BW)
                matrix = _arrow_rotation(fx, fz) if body_weights > 0 else _Y_TO_Z.copy()
                matrix[:3, 3] = contacts[j]
                node = frame[f"pinid/grf/{name}"]
                node.set_transform(matrix)
                length = GRF_METRES_PER_BODY_WEIGHT * body_weights
                scale = ([1.0, length, 1.0] if body_weights >= GRF_HIDDEN_BELOW_BW
                         else [1e-4, 1e-4, 1e-4])
                node.set_property("scale", "vector3", scale)
    vis.set_animation(animation, play=True, repetitions=10**6 if loop else 1)
    return SceneInfo(duration_s=t1 - t0, frames=n_frames, fps=fps, speed=speed, ghost=has_ghost,
                     grf=None if grf is None else grf.origin, camera_distance_m=distance)


def _check_speed(speed: float) -> float:
    try:
        speed = float(speed)
    except (TypeError, ValueError):
        raise InputError("speed", f"{speed!r} is not a number", "0.01 to 100") from None
    if not (0.01 <= speed <= 100.0):
        raise InputError("speed", f"{speed:g} is out of range", "0.01 to 100")
    return speed


# --------------------------------------------------------------------------------------------
# Offline HTML
# --------------------------------------------------------------------------------------------


class _Reply:
    def __init__(self):
        self.last = b""

    def send(self, data: bytes) -> None:
        self.last = data


class InProcessWindow:
    """A meshcat window recording the scene in process with meshcat's own server logic.

    ``Visualizer(window=InProcessWindow())`` accepts every command; ``static_html()`` returns
    exactly what meshcat's ZeroMQ server would (same scene tree, same HTML template, same
    inlined ``main.min.js``), without a subprocess or a port.
    """

    def __init__(self):
        bridge = ZMQWebSocketBridge.__new__(ZMQWebSocketBridge)
        bridge.tree = SceneTree()
        bridge.websocket_pool = set()
        bridge.zmq_socket = _Reply()
        self._bridge = bridge
        self.web_url = None

    def _handle(self, frames: list[bytes]) -> bytes:
        self._bridge.handle_zmq(frames)
        return self._bridge.zmq_socket.last

    def send(self, command) -> None:
        data = command.lower()
        reply = self._handle([data["type"].encode("utf-8"), data["path"].encode("utf-8"),
                              umsgpack.packb(data)])
        if reply != b"ok":
            raise PinidError(f"meshcat rejected a {data['type']} command: {reply!r}")

    def get_scene(self) -> str:
        return self._handle([b"get_scene"]).decode("utf-8")

    def close(self) -> None:
        pass


_SEEK_SCRIPT = """
<script>
/* pinid: open this file with #t=SECONDS to start paused at that time of the motion. */
(function () {
  var match = /(?:^#|[#&])t=([-+0-9.eE]+)/.exec(window.location.hash);
  if (!match) { return; }
  var seconds = parseFloat(match[1]), speed = %(speed)r;
  function seek() {
    var animator = viewer.animator;
    if (!animator.actions.length) { setTimeout(seek, 10); return; }
    animator.pause();
    animator.seek(seconds / speed);
    animator.display_progress(seconds / speed);
  }
  seek();
})();
</script>
"""


def _finish_html(html: str, title: str, speed: float) -> str:
    html = html.replace("<title>MeshCat</title>", f"<title>{_escape(title)}</title>", 1)
    marker = "</body>"
    index = html.rfind(marker)
    if index < 0:
        raise PinidError("meshcat's static HTML has no </body>; cannot finish the replay file")
    return html[:index] + _SEEK_SCRIPT % {"speed": float(speed)} + html[index:]


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def replay_html_text(source: Any, speed: float = 1.0, fps: float = DEFAULT_FPS
                     ) -> tuple[str, SceneInfo]:
    """The self-contained replay HTML of ``source`` (see :func:`replay_html`) and scene info."""
    source = load_replay_source(source)
    vis = meshcat.Visualizer(window=InProcessWindow())
    info = build_scene(vis, source, speed=speed, fps=fps)
    return _finish_html(vis.static_html(), source.title, info.speed), info


def replay_html(source: Any, out_html: str | os.PathLike, speed: float = 1.0,
                fps: float = DEFAULT_FPS) -> Path:
    """Write the replay of a trial or result (path, ``Trial``, result dict) as one HTML file.

    The file plays offline in any WebGL browser; it is written atomically. Returns its path.
    """
    html, _ = replay_html_text(source, speed=speed, fps=fps)
    return write_text_atomic(out_html, html)


def run_demo_replay(result_or_trial_path: str | os.PathLike, out_html: str | os.PathLike
                    ) -> Path:
    """``pinid demo``'s replay: write the HTML of its identification (or trial); print the path."""
    path = replay_html(result_or_trial_path, out_html)
    print(f"Replay: {path}")
    return path


# --------------------------------------------------------------------------------------------
# Live viewer
# --------------------------------------------------------------------------------------------


class LiveViewer:
    """A meshcat server child process bound to 127.0.0.1 and a visualizer connected to it.

    Use as a context manager or call :meth:`close`; closing terminates the server process (and
    is also registered with ``atexit``).
    """

    def __init__(self, startup_timeout_s: float = 20.0):
        command = [sys.executable, "-u", "-m", "pinid._meshcat_server"]
        env = dict(os.environ)
        package_root = str(Path(__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (package_root, env.get("PYTHONPATH", "")) if p)
        env["PYTHONWARNINGS"] = "ignore"
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        stdin=subprocess.DEVNULL, env=env)
        atexit.register(self.close)
        try:
            self.zmq_url, self.url = self._read_urls(startup_timeout_s)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.visualizer = meshcat.Visualizer(zmq_url=self.zmq_url)
        except BaseException:
            self.close()
            raise

    def _read_urls(self, timeout_s: float) -> tuple[str, str]:
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout_s
        while len(urls) < 2:
            if time.monotonic() > deadline:
                raise PinidError("the meshcat server did not start in time")
            line = self.process.stdout.readline().decode("utf-8", "replace").strip()
            if not line and self.process.poll() is not None:
                error = self.process.stderr.read().decode("utf-8", "replace").strip()
                raise PinidError("the meshcat server exited at start: "
                                 + (error.splitlines()[-1] if error else "no message"))
            for key in ("zmq_url", "web_url"):
                if line.startswith(key + "="):
                    urls[key] = line.split("=", 1)[1]
        return urls["zmq_url"], urls["web_url"]

    def close(self) -> None:
        """Terminate the server process (meshcat 0.3.2's ``Visualizer.close()`` raises)."""
        process = self.process
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        for stream in (process.stdout, process.stderr):
            if stream is not None:
                stream.close()
        atexit.unregister(self.close)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve(source: Any, speed: float = 1.0, fps: float = DEFAULT_FPS, block: bool = True,
          open_browser: bool = False, print_fn: Callable[[str], None] | None = None
          ) -> LiveViewer | None:
    """Replay ``source`` in the live meshcat viewer on 127.0.0.1 and print its URL.

    With ``block`` (the CLI), wait until Ctrl-C or SIGTERM, then shut the server down and return
    None. Without, return the running :class:`LiveViewer`; the caller closes it.
    """
    if print_fn is None:
        def print_fn(text: str) -> None:
            print(text, flush=True)
    source = load_replay_source(source)
    _check_speed(speed)
    if not block:
        return _start_viewer(source, speed, fps, open_browser, print_fn)
    # Ctrl-C and SIGTERM set a flag rather than raise: Python prints and swallows a
    # KeyboardInterrupt that lands inside a finalizer, a flag cannot be lost (one clean-clone
    # run saw the CLI ignore a Ctrl-C for 20 s). A Ctrl-C during start-up stops right after it.
    stop = threading.Event()
    handled = ((signal.SIGINT, signal.SIGTERM)
               if threading.current_thread() is threading.main_thread() else ())
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.set()) for sig in handled}
    viewer = None
    try:
        viewer = _start_viewer(source, speed, fps, open_browser, print_fn)
        if not stop.is_set():
            print_fn("Press Ctrl-C to stop the viewer.")
        while not stop.wait(0.2):
            if viewer.process.poll() is not None:
                raise PinidError("the meshcat server stopped unexpectedly")
        print_fn("Viewer stopped.")
    except KeyboardInterrupt:  # raised some other way (e.g. by print_fn)
        print_fn("Viewer stopped.")
    finally:
        if viewer is not None:
            viewer.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return None


def _start_viewer(source: ReplaySource, speed, fps, open_browser, print_fn) -> LiveViewer:
    viewer = LiveViewer()
    try:
        info = build_scene(viewer.visualizer, source, speed=speed, fps=fps)
        print_fn(f"Replay ({source.kind}, {info.duration_s:.2f} s): open {viewer.url}")
        if open_browser:
            viewer.visualizer.open()
    except BaseException:
        viewer.close()
        raise
    return viewer
