"""Read a C3D file (markers, force plates, events) into a pinid Trial, through a marker map.

The file is read with ``ezc3d`` (imported inside the functions). A *marker map* (TOML) names,
per leg, the file's labels of each landmark; a list of labels means their midpoint::

    [right]
    hip = "RHJC"                 # hip joint centre (or the greater trochanter)
    knee = "RKJC"                # knee joint centre (or the lateral epicondyle)
    ankle = "RAJC"               # ankle joint centre (or the lateral malleolus)
    heel = "RCAL"
    toe = ["RMT1", "RMT2"]
    shoulder = "RSHO"            # optional
    [left]
    ...
    [trunk]                      # optional: the top of the trunk, instead of the shoulders
    top = ["C7", "CLAV"]
    [pelvis]                     # optional: hips from the pelvis markers (Harrington 2007),
    right_asis = "RASI"          # for the legs whose section gives no hip
    left_asis = "LASI"
    right_psis = "RPSI"
    left_psis = "LPSI"

- hip joint centres without a hip label: Harrington et al. (2007, J Biomech 40:595) from the
  pelvis markers, in the pelvis frame (x anterior, y superior, z right; origin mid-ASIS):
  x = −0.24 PD − 9.9 mm, y = −0.30 PW − 10.9 mm, z = ±(0.33 PW + 7.3 mm), PW the ASIS
  distance, PD the mid-ASIS to mid-PSIS distance;
- plane: vertical = the lab axis along which the hips stand highest above the heels (z in most
  labs, y in some); forward = the horizontal travel of the hip midpoint over the window;
  model x = forward, z = up, both relative to the lab origin (m);
- coordinates: as :func:`pinid.io.moore.coordinates_from_markers` (thigh hip → knee, shank
  knee → ankle, foot heel → toe, trunk hips → shoulders). Without shoulder or trunk labels the
  trunk is "not measured" and the hips are taken against the vertical;
- window: ``start_s`` (s in the file's time) and ``duration_s``; by default the longest stretch
  in which every mapped marker is seen (gaps of at most ``max_gap_s`` filled by a cubic
  spline). A longer gap inside a chosen window is an error naming the marker and the time;
- belt speed: 0 (overground);
- events: the file's ``EVENT`` group (Foot Strike/Foot Off with a Left/Right context, or
  LHS/RHS/LTO/RTO labels) where it has one; else each force plate's vertical force crossing
  0.05 body weights (:mod:`pinid.events`), each event then moved out to where the force stands
  at the plate's floor (:data:`PLATE_FLOOR_N` above its baseline), the contact given to the foot
  nearest the centre of pressure; the steps off the plates from the markers (heel strike at
  the heel's most forward point relative to the hips, toe-off at the toe's most backward
  point), shifted by the median time from these marker events to the plates' own for the
  steps on the plates. A file with neither an EVENT group nor a plate contact in the window
  is refused unless the events are asked from the markers alone (``events_from="markers"``,
  unshifted);
- mass and height: the file's ``PROCESSING`` Bodymass and Height where present, else given.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..anthropometry import Participant
from ..conventions import GRAVITY_MPS2, SIDES
from ..errors import InputError, PathError, check_number
from ..events import CONTACT_THRESHOLD_BW, MINIMUM_PHASE_S, gait_events
from ..trial import GaitEvents, Trial, check_trial_ranges
from .moore import READ_MARKERS, coordinates_from_markers, marker_name
from .table import _safe_name, _window_events

LANDMARKS: tuple[str, ...] = ("hip", "knee", "ankle", "heel", "toe")
"""Landmarks a map must give for each leg (``shoulder`` is optional; ``hip`` too with a
``[pelvis]`` section)."""
PELVIS_KEYS: tuple[str, ...] = ("right_asis", "left_asis", "right_psis", "left_psis")
HARRINGTON: dict[str, str] = {"r": "RHJC (Harrington)", "l": "LHJC (Harrington)"}
"""Names of the hip joint centres computed from the pelvis markers."""
SIDE_SECTIONS: dict[str, str] = {"r": "right", "l": "left"}
DEFAULT_MAX_GAP_S = 0.1
UNIT_M: dict[str, float] = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
EVENT_SOURCES: tuple[str, ...] = ("auto", "plates", "markers")
"""``events_from`` choices: the EVENT group if any, else the plates (with the markers for the
steps off them); the plates (and markers) whatever the group; the heel and toe markers alone."""
PLATE_FLOOR_N = 10.0
"""A plate's contacts are found where the vertical force crosses 0.05 body weights (as
``import moore`` finds them), then timed where the force stands at this many newtons above the
plate's baseline (or 5 standard deviations of its unloaded noise, if more): a toe unloads
slowly, so the 0.05-BW crossing comes tens of ms before the foot leaves the plate, which is
where labs' own event marking puts the toe-off."""
PLATE_REFINE_S = 0.1
"""The longest a plate event is moved out of its contact by the floor (s)."""
KINEMATIC_MATCH_S = 0.15
"""A plate event replaces the marker-based event of the same kind within this time (s)."""


class C3DError(InputError):
    """A C3D file or marker map that cannot be read into a trial."""


@dataclass(frozen=True)
class MarkerMap:
    """Labels of each landmark: ``legs[side][landmark]`` and the optional trunk top."""

    legs: dict[str, dict[str, tuple[str, ...]]]
    trunk_top: tuple[str, ...] = ()
    pelvis: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def labels(self) -> tuple[str, ...]:
        """The file's labels the map uses, and the hips it computes."""
        names = [n for leg in self.legs.values() for group in leg.values() for n in group]
        pelvis = [n for group in self.pelvis.values() for n in group]
        return tuple(dict.fromkeys([*names, *self.trunk_top, *pelvis]))

    @property
    def file_labels(self) -> tuple[str, ...]:
        return tuple(n for n in self.labels if n not in HARRINGTON.values())

    def fields_of(self, label: str) -> tuple[str, ...]:
        """The map's fields (``right.knee``, ``trunk.top``, ``pelvis.left_asis``) naming
        ``label``."""
        fields = [f"{SIDE_SECTIONS[side]}.{landmark}" for side, leg in self.legs.items()
                  for landmark, names in leg.items() if label in names]
        fields += ["trunk.top"] if label in self.trunk_top else []
        fields += [f"pelvis.{key}" for key, names in self.pelvis.items() if label in names]
        return tuple(fields)

    @property
    def trunk_measured(self) -> bool:
        return bool(self.trunk_top) or all("shoulder" in leg for leg in self.legs.values())


def _labels(where: str, entry: Any) -> tuple[str, ...]:
    names = (entry,) if isinstance(entry, str) else entry
    if not isinstance(names, list | tuple) or not names or not all(
            isinstance(n, str) and n for n in names):
        raise C3DError(where, f"is {entry!r}", "a label or a list of labels")
    return tuple(names)


def marker_map_from_dict(data: dict[str, Any]) -> MarkerMap:
    """A :class:`MarkerMap` from a parsed map (see the module docstring)."""
    unknown = sorted(set(data) - {"right", "left", "trunk", "pelvis"})
    if unknown:
        raise C3DError(unknown[0], "is not a section of a marker map",
                       "right, left, trunk, pelvis")
    pelvis_data = data.get("pelvis", {})
    if not isinstance(pelvis_data, dict) or (pelvis_data and set(pelvis_data) != set(
            PELVIS_KEYS)):
        raise C3DError("pelvis", f"is {pelvis_data!r}", "exactly " + ", ".join(PELVIS_KEYS))
    pelvis = {k: _labels(f"pelvis.{k}", v) for k, v in pelvis_data.items()}
    legs = {}
    for side, section in SIDE_SECTIONS.items():
        leg = data.get(section)
        if not isinstance(leg, dict):
            raise C3DError(section, "is missing" if leg is None else f"is {leg!r}",
                           f"a [{section}] table")
        extra = sorted(set(leg) - {*LANDMARKS, "shoulder"})
        if extra:
            raise C3DError(f"{section}.{extra[0]}", "is not a landmark",
                           ", ".join((*LANDMARKS, "shoulder")))
        for landmark in LANDMARKS:
            if landmark not in leg and not (landmark == "hip" and pelvis):
                raise C3DError(f"{section}.{landmark}", "is missing", "a label of the file")
        legs[side] = {k: _labels(f"{section}.{k}", v) for k, v in leg.items()}
        legs[side].setdefault("hip", (HARRINGTON[side],))
    trunk = data.get("trunk", {})
    if not isinstance(trunk, dict) or set(trunk) - {"top"}:
        raise C3DError("trunk", f"is {trunk!r}", "a [trunk] table with top = labels")
    top = _labels("trunk.top", trunk["top"]) if "top" in trunk else ()
    if ("shoulder" in legs["r"]) != ("shoulder" in legs["l"]):
        raise C3DError("right.shoulder" if "shoulder" in legs["l"] else "left.shoulder",
                       "is missing", "shoulders on both sides, or neither")
    return MarkerMap(legs, top, pelvis)


def load_marker_map(path: str | os.PathLike) -> MarkerMap:
    """Read a marker map file (TOML); errors name the map's field."""
    path = Path(path)
    if not path.is_file():
        raise PathError("markers", f"{path} is not a file", "a TOML marker map")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise C3DError("markers", f"{path.name} is not valid TOML ({error})") from None
    return marker_map_from_dict(data)


@dataclass(frozen=True)
class C3DContent:
    """What a C3D file holds, in SI units: markers (label → n × 3, m; NaN where unseen)."""

    path: Path
    rate_hz: float
    time_s: np.ndarray
    markers: dict[str, np.ndarray]
    plates: list[dict[str, np.ndarray]]
    analog_rate_hz: float
    analog_time_s: np.ndarray
    events: dict[str, GaitEvents] | None
    mass_kg: float | None
    height_m: float | None
    subject: str


def _parameter(parameters: dict, group: str, name: str) -> Any:
    try:
        return parameters[group][name]["value"]
    except (KeyError, TypeError):
        return None


def _file_events(parameters: dict) -> dict[str, GaitEvents] | None:
    """Heel strikes and toe-offs of the ``EVENT`` group, in the file's time (s)."""
    used = _parameter(parameters, "EVENT", "USED")
    labels = _parameter(parameters, "EVENT", "LABELS") or []
    times = _parameter(parameters, "EVENT", "TIMES")
    if used is None or int(np.ravel(used)[0]) == 0 or times is None or not labels:
        return None
    contexts = _parameter(parameters, "EVENT", "CONTEXTS") or [""] * len(labels)
    times = np.asarray(times, float).reshape(2, -1)
    found: dict[str, dict[str, list[float]]] = {s: {"hs": [], "to": []} for s in SIDES}
    for k, label in enumerate(labels[:times.shape[1]]):
        text = label.strip().lower()
        context = (contexts[k] if k < len(contexts) else "").strip().lower()
        side = context[:1] if context[:1] in ("r", "l") else text[:1]
        kind = ("hs" if "strike" in text or text.endswith("hs") or text.endswith("fs")
                else "to" if "off" in text or text.endswith("to") else None)
        if side in SIDES and kind:
            found[side][kind].append(60.0 * times[0, k] + times[1, k])
    if not any(v for leg in found.values() for v in leg.values()):
        return None
    return {s: GaitEvents(np.unique(leg["hs"]), np.unique(leg["to"])) for s, leg in found.items()}


def _check_complete(path: Path) -> None:
    """Raise :class:`C3DError` if the file is shorter than its header's frames need."""
    import struct

    with path.open("rb") as handle:
        data = handle.read(512)
    if len(data) < 512:
        raise C3DError("file", f"{path.name} is truncated ({len(data)} bytes)", "a C3D file")
    parameter_block = data[0]
    if parameter_block < 2:
        raise C3DError("file", f"{path.name} is not a C3D file (parameters at block "
                       f"{parameter_block})", "a C3D file")
    with path.open("rb") as handle:
        handle.seek(512 * (parameter_block - 1) + 3)
        processor = handle.read(1)
    if processor != b"T":  # 84: Intel (little-endian); DEC and MIPS files are not checked
        return
    points, analogs, first, last = struct.unpack("<4H", data[2:10])
    scale = struct.unpack("<f", data[12:16])[0]
    data_start = struct.unpack("<H", data[16:18])[0]
    if last >= 65535 or last < first:
        return
    frame_bytes = (4 * points + analogs) * (4 if scale < 0 else 2)
    needed = 512 * (data_start - 1) + (last - first + 1) * frame_bytes
    size = path.stat().st_size
    if size < needed:
        raise C3DError("file", f"{path.name} is truncated ({size} bytes; its header's "
                       f"{last - first + 1} frames need {needed})", "a complete C3D file")


def read_c3d(path: str | os.PathLike) -> C3DContent:
    """Markers, force plates (ezc3d's platform filter), events and subject of a C3D file."""
    import ezc3d

    path = Path(path)
    if not path.is_file():
        raise PathError("file", f"{path} is not a file", "a C3D file")
    with path.open("rb") as handle:
        head = handle.read(2)
    if len(head) < 2 or head[1] != 0x50:
        raise C3DError("file", f"{path.name} is not a C3D file (no C3D header)", "a C3D file")
    _check_complete(path)
    try:
        c3d = ezc3d.c3d(str(path), extract_forceplat_data=True)
    except Exception as error:  # ezc3d raises plain RuntimeError/IndexError on bad files
        raise C3DError("file", f"{path.name} cannot be read as C3D ({error})") from None
    parameters = c3d["parameters"]
    rate = float(np.ravel(_parameter(parameters, "POINT", "RATE"))[0])
    unit = (_parameter(parameters, "POINT", "UNITS") or ["mm"])[0].strip().lower()
    if unit not in UNIT_M:
        raise C3DError("POINT.UNITS", f"is {unit!r}", "mm, cm or m")
    points = np.asarray(c3d["data"]["points"], float)[:3] * UNIT_M[unit]
    labels = list(_parameter(parameters, "POINT", "LABELS") or [])
    more = 2
    while _parameter(parameters, "POINT", f"LABELS{more}") is not None:  # over 255 markers
        labels += list(_parameter(parameters, "POINT", f"LABELS{more}"))
        more += 1
    labels = [label.strip() for label in labels][:points.shape[1]]
    first = int(c3d["header"]["points"]["first_frame"])
    n = points.shape[2]
    if n < 3 or not labels:
        raise C3DError("file", f"{path.name} holds {n} frames of {len(labels)} markers",
                       "a motion capture")
    markers = {label: points[:, k].T.copy() for k, label in enumerate(labels)}
    analog_rate = float(np.ravel(_parameter(parameters, "ANALOG", "RATE") or [0.0])[0])
    plates = []
    for plate in c3d["data"].get("platform", []):
        scale = UNIT_M.get(str(plate.get("unit_position", "mm")).strip().lower(), 1e-3)
        plates.append({"force_n": np.asarray(plate["force"], float).T,
                       "cop_m": np.asarray(plate["center_of_pressure"], float).T * scale,
                       "corners_m": np.asarray(plate["corners"], float).T * scale})
    analog_n = plates[0]["force_n"].shape[0] if plates else 0
    analog_time = first / rate + np.arange(analog_n) / max(analog_rate, 1.0)
    mass = _parameter(parameters, "PROCESSING", "Bodymass")
    height = _parameter(parameters, "PROCESSING", "Height")
    mass_kg = float(np.ravel(mass)[0]) if mass is not None and np.size(mass) else None
    height_m = float(np.ravel(height)[0]) if height is not None and np.size(height) else None
    if height_m is not None and height_m > 10.0:  # Vicon stores the height in mm
        height_m /= 1000.0
    names = _parameter(parameters, "SUBJECTS", "NAMES") or []
    return C3DContent(path, rate, (first + np.arange(n)) / rate, markers, plates, analog_rate,
                      analog_time, _file_events(parameters), mass_kg or None, height_m or None,
                      names[0].strip() if names else "")


@dataclass(frozen=True)
class MarkerGap:
    """A run of unseen frames of one label that the reader filled: start (s), duration (s)."""

    label: str
    start_s: float
    duration_s: float


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _seen_window(content: C3DContent, labels: tuple[str, ...], max_gap_s: float
                 ) -> tuple[float, float]:
    """The longest stretch (s) in which every label is seen, bar gaps up to ``max_gap_s``."""
    usable = np.ones(len(content.time_s), bool)
    for label in labels:
        lost = np.isnan(content.markers[label][:, 0])
        for first, end in _runs(lost):
            long = (end - first) / content.rate_hz > max_gap_s
            if long or first == 0 or end == len(lost):
                usable[first:end] = False
    runs = _runs(usable)
    if not runs:
        raise C3DError("markers", "no frame has every mapped marker",
                       "a file in which the mapped markers are seen")
    first, end = max(runs, key=lambda r: r[1] - r[0])
    return float(content.time_s[first]), float(content.time_s[end - 1])


def _filled(content: C3DContent, label: str, window: tuple[float, float], max_gap_s: float
            ) -> tuple[np.ndarray, list[MarkerGap]]:
    """The label's n × 3 positions with gaps up to ``max_gap_s`` in the window filled."""
    from scipy.interpolate import CubicSpline

    xyz, time = content.markers[label], content.time_s
    lost = np.isnan(xyz).any(axis=1)
    inside = (time >= window[0] - 1e-9) & (time <= window[1] + 1e-9)
    gaps = []
    for first, end in _runs(lost & inside):
        start = float(time[first])
        duration = (end - first) / content.rate_hz
        at_edge = first == 0 or end == len(lost) or lost[first - 1] or lost[end]
        if duration > max_gap_s or (at_edge and (lost[:first].all() or lost[end:].all())):
            raise C3DError(label, f"is unseen for {duration:.3f} s from {start:.3f} s",
                           f"gaps of at most {max_gap_s:g} s (--max-gap) inside the window")
        gaps.append(MarkerGap(label, start, duration))
    for first, end in _runs(lost & inside):  # the whole run, also beyond the window
        while first > 0 and lost[first - 1]:
            first -= 1
        while end < len(lost) and lost[end]:
            end += 1
        if (end - first) / content.rate_hz > max_gap_s:
            raise C3DError(label, f"is unseen for {(end - first) / content.rate_hz:.3f} s "
                           f"from {time[first]:.3f} s", f"gaps of at most {max_gap_s:g} s "
                           "(--max-gap) with samples on both sides")
    if gaps:
        seen = ~lost
        xyz = xyz.copy()
        xyz[lost & inside] = CubicSpline(time[seen], xyz[seen], axis=0)(time[lost & inside])
    return xyz, gaps


def _mean_position(points: dict[str, np.ndarray], labels: tuple[str, ...]) -> np.ndarray:
    return np.mean([points[label] for label in labels], axis=0)


def harrington_hips(markers: dict[str, np.ndarray], pelvis: dict[str, tuple[str, ...]]
                    ) -> dict[str, np.ndarray]:
    """Hip joint centres (side → n × 3, m) from the ASIS and PSIS (Harrington et al. 2007)."""
    def unit(v: np.ndarray) -> np.ndarray:
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    r_asis, l_asis = (_mean_position(markers, pelvis[k]) for k in ("right_asis", "left_asis"))
    psis = 0.5 * (_mean_position(markers, pelvis["right_psis"])
                  + _mean_position(markers, pelvis["left_psis"]))
    origin = 0.5 * (r_asis + l_asis)
    z = unit(r_asis - l_asis)                 # right
    y = unit(np.cross(z, origin - psis))      # superior
    x = np.cross(y, z)                        # anterior
    width = np.linalg.norm(r_asis - l_asis, axis=1, keepdims=True)
    depth = np.linalg.norm(origin - psis, axis=1, keepdims=True)
    hips = {}
    for side, sign in (("r", 1.0), ("l", -1.0)):
        hips[side] = (origin + x * (-0.24 * depth - 0.0099) + y * (-0.30 * width - 0.0109)
                      + z * sign * (0.33 * width + 0.0073))
    return hips


def _kinematic_events(time_s: np.ndarray, heel_x: np.ndarray, toe_x: np.ndarray,
                      hip_x: np.ndarray) -> GaitEvents:
    """Heel strikes at the heel's most forward points relative to the hips, toe-offs at the
    toe's most backward points (x forward, m)."""
    from scipy.signal import find_peaks

    step = float(time_s[1] - time_s[0])
    spacing = max(1, int(round(0.4 / step)))
    strikes, _ = find_peaks(heel_x - hip_x, distance=spacing, prominence=0.1)
    offs, _ = find_peaks(-(toe_x - hip_x), distance=spacing, prominence=0.1)
    return GaitEvents(time_s[strikes], time_s[offs])


def _plate_contacts(content: C3DContent, weight_n: float, feet: dict[str, np.ndarray]
                    ) -> tuple[dict[str, GaitEvents], int]:
    """Events of the plate contacts, each given to the foot nearest its centre of pressure;
    and the number of plates that were hit."""
    found: dict[str, dict[str, list[float]]] = {s: {"hs": [], "to": []} for s in SIDES}
    hit = 0
    t = content.analog_time_s
    for k, plate in enumerate(content.plates):
        vertical = plate["force_n"][:, 2]
        if np.nanmedian(vertical[np.abs(vertical) > 0.2 * weight_n] if np.any(
                np.abs(vertical) > 0.2 * weight_n) else [1.0]) < 0:
            vertical = -vertical
        vertical = np.nan_to_num(vertical)
        grf = np.zeros((8, len(t)))
        grf[1] = vertical
        events = gait_events(t, grf, weight_n, CONTACT_THRESHOLD_BW, MINIMUM_PHASE_S)["r"]
        loaded = vertical > CONTACT_THRESHOLD_BW * weight_n
        floor = _plate_floor_n(vertical, content.analog_rate_hz, CONTACT_THRESHOLD_BW * weight_n)
        if not loaded.any():
            continue
        hit += 1
        for first, end in _runs(loaded):
            if (end - first) / content.analog_rate_hz < MINIMUM_PHASE_S:
                continue
            cop = np.nanmedian(plate["cop_m"][first:end, :2], axis=0)
            corners = plate["corners_m"][:, :2]
            low, high = corners.min(axis=0) - 0.05, corners.max(axis=0) + 0.05
            if np.any(cop < low) or np.any(cop > high):
                raise C3DError(f"plate {k + 1}", f"centre of pressure ({cop[0]:.3f}, "
                               f"{cop[1]:.3f}) m lies outside the plate in the contact from "
                               f"{t[first]:.3f} to {t[end - 1]:.3f} s",
                               "a plate whose CORNERS, ORIGIN and calibration match its "
                               "analogs")
            middle = 0.5 * (t[first] + t[end - 1])
            distance = {s: np.linalg.norm(np.array([np.interp(middle, content.time_s, f[:, i])
                                                    for i in (0, 1)]) - cop)
                        for s, f in feet.items()}
            if not all(np.isfinite(list(distance.values()))):
                continue  # the feet are not seen: outside the window
            side = min(distance, key=lambda s: distance[s])
            strikes = events.heel_strike_s[(events.heel_strike_s >= t[first] - 0.01)
                                           & (events.heel_strike_s <= t[end - 1])]
            offs = events.toe_off_s[(events.toe_off_s >= t[first])
                                    & (events.toe_off_s <= t[min(end, len(t) - 1)] + 0.01)]
            found[side]["hs"] += [_at_floor(t, vertical, v, floor, -1) for v in strikes]
            found[side]["to"] += [_at_floor(t, vertical, v, floor, +1) for v in offs]
    return {s: GaitEvents(np.sort(v["hs"]), np.sort(v["to"])) for s, v in found.items()}, hit


def _plate_floor_n(vertical: np.ndarray, rate_hz: float, threshold_n: float) -> float:
    """The force (N) at which a plate's contact starts and ends: its unloaded baseline plus
    the larger of :data:`PLATE_FLOOR_N` and 5 standard deviations of its unloaded noise (robust,
    from the samples at least 50 ms from any load), never above ``threshold_n``."""
    loaded = vertical > threshold_n
    margin = max(1, int(round(0.05 * rate_hz)))
    near = np.convolve(loaded, np.ones(2 * margin + 1), "same") > 0
    quiet = vertical[~near]
    if quiet.size < 10:
        return min(PLATE_FLOOR_N, threshold_n)
    baseline = float(np.median(quiet))
    noise = 1.4826 * float(np.median(np.abs(quiet - baseline)))
    return min(baseline + max(PLATE_FLOOR_N, 5.0 * noise), threshold_n)


def _at_floor(time_s: np.ndarray, vertical: np.ndarray, event_s: float, floor_n: float,
              direction: int) -> float:
    """``event_s`` (a crossing of the detection threshold) moved out of the contact to where the
    force last (heel strike, ``direction`` −1) or first (toe-off, +1) stands at ``floor_n``,
    interpolated linearly; unchanged when the force does not come down to it within
    :data:`PLATE_REFINE_S` (another foot on the plate)."""
    k = int(np.searchsorted(time_s, event_s))  # first sample after the crossing
    k = k if direction < 0 else k - 1          # the contact's first / last loaded sample
    if not 0 <= k < len(time_s):
        return event_s
    j = k
    while 0 <= j + direction < len(time_s) and vertical[j + direction] > floor_n:
        j += direction
        if abs(time_s[j] - event_s) > PLATE_REFINE_S:
            return event_s
    out = j + direction
    if not 0 <= out < len(time_s):
        return event_s
    inside, outside = vertical[j], vertical[out]
    fraction = (inside - floor_n) / (inside - outside) if inside != outside else 0.0
    return float(time_s[j] + fraction * (time_s[out] - time_s[j]))


def _plate_offsets(kinematic: dict[str, GaitEvents], plate: dict[str, GaitEvents]
                   ) -> dict[str, float]:
    """Per kind of event, the median time (s) from a marker event to the plate event that
    matches it (within :data:`KINEMATIC_MATCH_S`), over both legs; 0 without a match."""
    offsets = {}
    for kind in ("heel_strike_s", "toe_off_s"):
        pairs = []
        for side in SIDES:
            ours = getattr(kinematic[side], kind)
            for value in getattr(plate[side], kind):
                if ours.size and np.min(np.abs(ours - value)) <= KINEMATIC_MATCH_S:
                    pairs.append(float(value - ours[np.argmin(np.abs(ours - value))]))
        offsets[kind] = float(np.median(pairs)) if pairs else 0.0
    return offsets


def _merged(kinematic: GaitEvents, plate: GaitEvents, offsets: dict[str, float]
            ) -> tuple[GaitEvents, int]:
    """Marker events, shifted by ``offsets`` (s), with those the plates saw replaced by the
    plates' times; and the number of plate events used."""
    replaced = 0
    result = []
    for kind in ("heel_strike_s", "toe_off_s"):
        ours = list(getattr(kinematic, kind) + offsets[kind])
        for value in getattr(plate, kind):
            near = [i for i, v in enumerate(ours) if abs(v - value) <= KINEMATIC_MATCH_S]
            if near:
                ours.pop(min(near, key=lambda i: abs(ours[i] - value)))
            ours.append(float(value))
            replaced += 1
        result.append(np.sort(np.asarray(ours, float)))
    return GaitEvents(*result), replaced


def _up_rotation(content: C3DContent, hips: tuple[str, ...], heels: tuple[str, ...]
                 ) -> tuple[np.ndarray, str]:
    """The rotation (3 × 3) taking the lab's vertical axis to +z, and that axis's name."""
    height = np.nanmean(_mean_position(content.markers, hips)
                        - _mean_position(content.markers, heels), axis=0)
    if not np.all(np.isfinite(height)):
        raise C3DError("markers", "the hips and heels are never seen together",
                       "hip and heel labels seen in the same frames")
    axis = int(np.argmax(np.abs(height)))
    sign = 1.0 if height[axis] > 0 else -1.0
    rotation = {0: np.array([[0.0, 1, 0], [0, 0, 1], [1, 0, 0]]),
                1: np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]), 2: np.eye(3)}[axis]
    if sign < 0:
        rotation = np.diag([1.0, -1.0, -1.0]) @ rotation
    return rotation, ("+" if sign > 0 else "-") + "XYZ"[axis]


def _rotated(content: C3DContent, rotation: np.ndarray) -> C3DContent:
    """``content`` with markers and plates in the rotated lab frame."""
    import dataclasses

    if np.allclose(rotation, np.eye(3)):
        return content
    plates = [{k: v @ rotation.T for k, v in plate.items()} for plate in content.plates]
    return dataclasses.replace(content, markers={k: v @ rotation.T
                                                 for k, v in content.markers.items()},
                               plates=plates)


def _agreement(file_events: dict[str, GaitEvents], plate_events: dict[str, GaitEvents],
               window: tuple[float, float]) -> tuple[int, float] | None:
    """(count, largest |difference| in s) of the plates' events in the window against the
    nearest file event of the same leg and kind; None without plate events."""
    differences = []
    for side in SIDES:
        for kind in ("heel_strike_s", "toe_off_s"):
            theirs = getattr(file_events[side], kind)
            for value in getattr(plate_events[side], kind):
                if window[0] <= value <= window[1] and theirs.size:
                    differences.append(float(np.min(np.abs(theirs - value))))
    return (len(differences), max(differences)) if differences else None


def _no_events(content: C3DContent, hit: int, window: tuple[float, float]) -> None:
    """Raise the error of a file whose gait events cannot be found."""
    group = ("no EVENT group" if content.events is None
             else "an EVENT group (ignored by --events-from plates)")
    plates = ("no force plates" if not content.plates
              else f"{len(content.plates)} force plates, none loaded above "
              f"{CONTACT_THRESHOLD_BW:g} body weights" if not hit
              else f"no contact of its force plates inside the window {window[0]:.3f}–"
              f"{window[1]:.3f} s")
    raise C3DError("events", f"{content.path.name} has {group} and {plates}: its gait "
                   "events cannot be found", "an EVENT group with Foot Strike/Foot Off "
                   "(or RHS/LTO ...) events, force plates, or --events-from markers (heel "
                   "strikes and toe-offs from the heel and toe markers, tens of ms less "
                   "accurate)")


@dataclass(frozen=True)
class ImportedC3D:
    """A trial read from a C3D file and what the reading found."""

    trial: Trial
    source: str
    rate_hz: float
    window_s: tuple[float, float]
    labels: tuple[str, ...]
    plates_hit: int
    plates: int
    event_source: str
    gaps_filled: tuple[MarkerGap, ...] = field(default_factory=tuple)
    forward: tuple[float, float] = (1.0, 0.0)
    vertical: str = "+Z"
    analog_rate_hz: float = 0.0
    plate_agreement: tuple[int, float] | None = None
    """(count, largest difference in s) of the plates' events against the EVENT group's."""

    @property
    def strides(self) -> dict[str, int]:
        return {s: max(len(e.heel_strike_s) - 1, 0) for s, e in self.trial.events.items()}

    def summary(self) -> str:
        """What was read, in a few lines (printed by ``pinid import c3d``)."""
        p = self.trial.participant
        gaps = ", ".join(f"{g.label} {1000 * g.duration_s:.0f} ms at {g.start_s:.2f} s"
                         for g in self.gaps_filled) or "none"
        events = self.trial.events
        return "\n".join([
            f"{self.source}: markers {self.rate_hz:g} Hz, analogs {self.analog_rate_hz:g} Hz; "
            f"window {self.window_s[0]:.3f}–"
            f"{self.window_s[1]:.3f} s, resampled at {self.trial.sample_rate_hz:.0f} Hz "
            f"({len(self.trial.time_s)} samples); participant {p.mass_kg:g} kg, "
            f"{p.height_m:g} m",
            f"labels used: {', '.join(self.labels)}; trunk "
            f"{'not measured' if self.trial.unmeasured else 'measured'}",
            f"vertical: lab {self.vertical}; walking direction (horizontal unit vector): "
            f"({self.forward[0]:.3f}, {self.forward[1]:.3f}); "
            f"pelvis travels {self.trial.q[-1, 0] - self.trial.q[0, 0]:.2f} m",
            f"plates hit: {self.plates_hit} of {self.plates}; events from {self.event_source}: "
            f"r {len(events['r'].heel_strike_s)} heel strikes, {len(events['r'].toe_off_s)} "
            f"toe-offs; l {len(events['l'].heel_strike_s)}, {len(events['l'].toe_off_s)}; "
            f"strides r {self.strides['r']}, l {self.strides['l']}"
            + ("" if self.plate_agreement is None else
               f"; the plates' {self.plate_agreement[0]} events lie within "
               f"{1000 * self.plate_agreement[1]:.0f} ms of the EVENT group's"),
            f"marker gaps filled: {gaps}",
        ])


def read_c3d_trial(path: str | os.PathLike, marker_map: MarkerMap,
                   start_s: float | None = None, duration_s: float | None = None,
                   mass_kg: float | None = None, height_m: float | None = None,
                   rate_hz: float = 50.0, max_gap_s: float = DEFAULT_MAX_GAP_S,
                   name: str | None = None, events_from: str = "auto") -> ImportedC3D:
    """A pinid :class:`~pinid.trial.Trial` from a C3D file (see the module docstring).

    ``start_s`` is in the file's time (s, the first frame's number over the rate);
    ``mass_kg`` and ``height_m`` override the file's parameters; ``events_from``: ``"auto"``
    (the ``EVENT`` group if any, else the plates and markers), ``"plates"`` (ignore the group)
    or ``"markers"`` (the heel and toe markers alone, for files without group or plates).
    """
    if events_from not in EVENT_SOURCES:
        raise C3DError("events_from", f"is {events_from!r}", ", ".join(EVENT_SOURCES))
    check_number("rate_hz", rate_hz, 20.0, 200.0, "Hz")
    check_number("max_gap_s", max_gap_s, 0.0, 10.0, "s")
    content = read_c3d(path)
    for label in marker_map.file_labels:
        if label not in content.markers:
            raise C3DError(", ".join(marker_map.fields_of(label)) or "markers",
                           f"names the label {label!r}, which {content.path.name} lacks",
                           "labels of the file: " + ", ".join(list(content.markers)[:12])
                           + (" ..." if len(content.markers) > 12 else ""))
    if marker_map.pelvis:
        import dataclasses

        computed = harrington_hips(content.markers, marker_map.pelvis)
        content = dataclasses.replace(content, markers={
            **content.markers, **{HARRINGTON[s]: computed[s] for s in SIDES}})
    mass = mass_kg if mass_kg is not None else content.mass_kg
    height = height_m if height_m is not None else content.height_m
    if mass is None:
        raise C3DError("mass_kg", f"{content.path.name} has no body mass", "--mass KG")
    if height is None:
        raise C3DError("height_m", f"{content.path.name} has no height", "--height M")
    participant = Participant(check_number("height_m", height, 0.5, 2.5, "m"),
                              check_number("mass_kg", mass, 10.0, 300.0, "kg"),
                              _safe_name(content.subject or "c3d"))
    first, last = float(content.time_s[0]), float(content.time_s[-1])
    if start_s is None and duration_s is None:
        window = _seen_window(content, marker_map.labels, max_gap_s)
    else:
        start = first if start_s is None else check_number("start_s", start_s, first, last,
                                                            "s (the file's time)")
        end = last if duration_s is None else start + check_number(
            "duration_s", duration_s, 3.0 / rate_hz, last - start, "s")
        window = (start, end)
    grid = window[0] + np.arange(int(math.floor((window[1] - window[0]) * rate_hz + 1e-6))
                                 + 1) / rate_hz
    if len(grid) < 3:
        raise C3DError("duration_s", f"the window holds {len(grid)} samples", "at least 3")
    rotation, vertical = _up_rotation(content, marker_map.legs["r"]["hip"]
                                      + marker_map.legs["l"]["hip"],
                                      marker_map.legs["r"]["heel"] + marker_map.legs["l"]["heel"])
    content = _rotated(content, rotation)
    lab, gaps = {}, []
    for label in marker_map.labels:
        lab[label], found = _filled(content, label, window, max_gap_s)
        gaps += found
    inside = (content.time_s >= window[0] - 1e-9) & (content.time_s <= window[1] + 1e-9)

    def landmark(side: str, name: str) -> np.ndarray:
        return _mean_position(lab, marker_map.legs[side][name])

    hips = 0.5 * (landmark("r", "hip") + landmark("l", "hip"))
    travel = hips[inside][-1, :2] - hips[inside][0, :2]
    if np.linalg.norm(travel) < 0.05:
        raise C3DError("markers", f"the hips travel {np.linalg.norm(travel):.3f} m in the "
                       "window", "overground walking (the pelvis moving forward)")
    forward = travel / np.linalg.norm(travel)

    def sagittal(xyz: np.ndarray) -> np.ndarray:
        values = np.column_stack([xyz[:, :2] @ forward, xyz[:, 2]])
        return np.column_stack([np.interp(grid, content.time_s[inside], c[inside])
                                for c in values.T])

    points: dict[str, np.ndarray] = {}
    for side in SIDES:
        for point in READ_MARKERS:
            if point == "shoulder":
                continue
            points[marker_name(side, point)] = sagittal(landmark(side, point))
    hip_mid = 0.5 * (points[marker_name("r", "hip")] + points[marker_name("l", "hip")])
    for side in SIDES:
        if marker_map.trunk_top:
            top = sagittal(_mean_position(lab, marker_map.trunk_top))
        elif "shoulder" in marker_map.legs[side]:
            top = sagittal(landmark(side, "shoulder"))
        else:  # trunk taken upright: the hips against the vertical
            top = hip_mid + np.array([0.0, 0.5])
        points[marker_name(side, "shoulder")] = top
    q = coordinates_from_markers(points)

    weight = participant.mass_kg * GRAVITY_MPS2
    grid_time = grid - grid[0]
    feet = {s: 0.5 * (landmark(s, "heel") + landmark(s, "toe")) for s in SIDES}
    use_plates = events_from != "markers" and bool(content.plates)
    plate_events, hit = _plate_contacts(content, weight, feet) if use_plates else (
        {s: GaitEvents(np.array([]), np.array([])) for s in SIDES}, 0)
    agreement = None
    if content.events is not None and events_from == "auto":
        events, source = content.events, "the file's EVENT group"
        agreement = _agreement(content.events, plate_events, window)
    else:
        step_time = content.time_s[inside]
        hip_x = (hips[inside, :2] @ forward)
        kinematic = {s: _kinematic_events(step_time, landmark(s, "heel")[inside, :2] @ forward,
                                          landmark(s, "toe")[inside, :2] @ forward, hip_x)
                     for s in SIDES}
        offsets = _plate_offsets(kinematic, plate_events)
        events, replaced = {}, 0
        for s in SIDES:
            events[s], count = _merged(kinematic[s], plate_events[s], offsets)
            replaced += count
        if events_from == "markers":
            source = "the markers (heel's most forward, toe's most backward point)"
        elif not replaced:
            _no_events(content, hit, window)
        else:
            source = (f"the plates ({replaced} events, found at {CONTACT_THRESHOLD_BW:g} body "
                      f"weights, timed at {PLATE_FLOOR_N:g} N) and the markers "
                      f"(shifted to the plates by {1000 * offsets['heel_strike_s']:+.0f} ms "
                      f"at heel strike, {1000 * offsets['toe_off_s']:+.0f} ms at toe-off)")
    events = _window_events(events, float(grid[0]), float(grid[-1]))
    trial = Trial(participant, grid_time, np.zeros(len(grid)), q, events,
                  name=_safe_name(name or content.path.stem),
                  unmeasured=() if marker_map.trunk_measured else ("trunk",))
    check_trial_ranges(trial)
    return ImportedC3D(trial, content.path.name, content.rate_hz, window, marker_map.labels,
                       hit, len(content.plates), source, tuple(gaps),
                       (float(forward[0]), float(forward[1])), vertical,
                       content.analog_rate_hz, agreement)

