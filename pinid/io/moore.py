"""Read a trial folder of the Moore, Hnat & van den Bogert (2015) data set into a pinid Trial.

:func:`read_moore_trial` turns ``T020/`` (format in :mod:`pinid.io.moore_files`) into a
:class:`~pinid.trial.Trial` on a uniform grid, by default 50 Hz (the identification's node rate,
:data:`pinid.synthetic.NODES_PER_SECOND`):

- participant: mass, height and sex from the meta file;
- time: ``FrameNumber`` / 100 s from the file's first frame (``TimeStamp``, the drifting D-Flow
  clock, only maps record rows and events onto it); the window starts at a mocap frame;
- segment: an event by letter or name, a start (s after the event starts) and a duration
  (default: to the next event);
- markers: lost samples (by the meta file's D-Flow version: repeated values or zeros) filled
  by a cubic spline when the gap is at most ``max_gap_s``; longer gaps in the window are an
  error naming the marker and the time. Then, optionally, a low-pass; then the markers are
  sampled on the output grid by linear interpolation (at 50 Hz that picks every other frame:
  no smoothing unless asked, as pinid's identification low-passes its start itself);
- coordinates (:mod:`pinid.conventions`), from the markers projected on the sagittal plane
  (model x = −Z, z = Y): pelvis x/z = midpoint of the greater trochanters (LGTRO/RGTRO);
  trunk lean = the hip-midpoint → shoulder-midpoint (LSHO/RSHO) line from vertical; each leg's
  thigh GTRO → LEK, shank LEK → LM and foot HEE → MT5 lines give hip flexion (thigh against
  trunk), knee flexion (shank against thigh) and plantarflexion (foot line against the
  perpendicular of the shank), zero when standing upright with the foot line level;
- belt speed: the mean of the two belts, interpolated onto the grid;
- gait events: from each plate's vertical force (FP1 left, FP2 right), heel strike where it
  rises above a threshold, toe-off where it falls below, crossings interpolated between frames.
  The default is pinid's own detection, the one its synthetic trials and the identification's
  contact-phase rows use: 0.05 body weights, no filter (on a synthetic round trip the events
  come back within 1 ms). The data set's reference practice — the force low-passed at 10 Hz,
  27 N — is ``event_threshold_n=27, event_lowpass_hz=10``; the filter spreads the force's
  steps, so it finds heel strikes 11–18 ms earlier and toe-offs 7–24 ms later than the
  unfiltered threshold, and then the identified swings are 1–2 nodes shorter than the
  model's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..conventions import GRAVITY_MPS2, SIDES
from ..errors import InputError, check_number
from ..events import CONTACT_THRESHOLD_BW, gait_events
from ..identification import lowpass
from ..trial import GaitEvents, Trial
from .moore_files import (
    FORCE_PLATES,
    MOCAP_FRAME_RATE_HZ,
    STANDARD_EVENTS,
    Mocap,
    MooreFileError,
    MooreMeta,
    Record,
    find_trial_files,
    read_meta,
    read_mocap,
    read_record,
)

DEFAULT_SAMPLE_RATE_HZ = 50.0
DEFAULT_MAX_GAP_S = 0.1
MARGIN_S = 1.0
"""Data read on each side of the window, so that filters and gap fills have neighbours."""
READ_MARKERS: dict[str, str] = {"shoulder": "SHO", "hip": "GTRO", "knee": "LEK",
                                "ankle": "LM", "heel": "HEE", "toe": "MT5"}
"""Landmark → marker stem (``L``/``R`` prefixed) of the markers the reader uses."""
SIDE_PREFIX: dict[str, str] = {"r": "R", "l": "L"}


def marker_name(side: str, landmark: str) -> str:
    """The marker of ``landmark`` on leg/side ``side`` (``"r"``, ``"l"``), e.g. RLEK."""
    return SIDE_PREFIX[side] + READ_MARKERS[landmark]


MARKERS_READ: tuple[str, ...] = tuple(marker_name(s, k) for k in READ_MARKERS for s in SIDES)


@dataclass(frozen=True)
class MarkerGap:
    """Lost samples of one marker that the reader filled: start (s) and duration (s)."""

    marker: str
    start_s: float
    duration_s: float


@dataclass(frozen=True)
class MooreImport:
    """An imported trial and what the reader found on the way."""

    trial: Trial
    meta: MooreMeta
    event: str
    window_s: tuple[float, float]
    mocap_rate_hz: float
    record_rate_hz: float
    gaps_filled: tuple[MarkerGap, ...]
    belt_difference_mps: float

    @property
    def strides(self) -> dict[str, int]:
        """Complete strides (heel strike to heel strike) of each leg in the window."""
        return {s: max(len(e.heel_strike_s) - 1, 0) for s, e in self.trial.events.items()}

    def summary(self) -> str:
        """What was read, in a few lines (printed by ``pinid import moore``)."""
        start, end = self.window_s
        gaps = ", ".join(f"{g.marker} {1000 * g.duration_s:.0f} ms at {g.start_s:.2f} s"
                         for g in self.gaps_filled) or "none"
        strides = self.strides
        return "\n".join([
            f"participant {self.trial.participant.name}: {self.trial.participant.mass_kg:g} kg, "
            f"{self.trial.participant.height_m:g} m, {self.trial.participant.sex}; "
            f"marker set {self.meta.marker_set}",
            f"mocap {self.mocap_rate_hz:.1f} Hz (D-Flow clock), record {self.record_rate_hz:.1f}"
            f" Hz; trial resampled at {self.trial.sample_rate_hz:.1f} Hz",
            f"event {self.event}: window {start:.2f}–{end:.2f} s ({end - start:.2f} s, "
            f"{len(self.trial.time_s)} samples)",
            f"strides: {strides['r']} right, {strides['l']} left; belt speed "
            f"{self.trial.belt_speed_mps.mean():.3f} ± {self.trial.belt_speed_mps.std():.3f} m/s"
            f" (belts differ by up to {self.belt_difference_mps:.3f} m/s)",
            f"marker gaps filled: {gaps}",
        ])


def _event_window(meta: MooreMeta, record: Record, event: str) -> tuple[str, int]:
    """(label "D: Longitudinal Perturbation", index in the record's events) of ``event``."""
    names = meta.events or STANDARD_EVENTS
    wanted = event.strip()
    letter = next((k for k in names if k.lower() == wanted.lower()), None)
    letter = letter or next((k for k, v in names.items() if v.lower() == wanted.lower()), None)
    in_file = [e.letter for e in record.events]
    if letter is None or letter not in in_file:
        listed = ", ".join(f"{k} ({names.get(k, '?')})" for k in dict.fromkeys(in_file))
        raise MooreFileError(record.path, "event", f"{event!r} is not in the file",
                             f"one of {listed or 'no events: the file has none'}")
    return f"{letter}: {names.get(letter, '?')}", in_file.index(letter)


def _lost(xyz: np.ndarray, repeats: bool | None) -> np.ndarray:
    """Per frame: is the marker lost? Zeros on all axes, or (old D-Flow) a repeated value."""
    zeros = np.all(xyz == 0.0, axis=1)
    repeated = np.zeros(len(xyz), bool)
    repeated[1:] = np.all(xyz[1:] == xyz[:-1], axis=1)
    if repeats is None:
        return zeros | repeated
    return repeated if repeats else zeros


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last + 1) index of each run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _filled_marker(mocap: Mocap, name: str, time_s: np.ndarray, xyz: np.ndarray,
                   repeats: bool | None, window: tuple[float, float], max_gap_s: float
                   ) -> tuple[np.ndarray, list[MarkerGap]]:
    """``xyz`` (n × 3) with lost samples filled by a cubic spline; error on long gaps."""
    from scipy.interpolate import CubicSpline

    lost = _lost(xyz, repeats)
    gaps = []
    for first, end in _runs(lost):
        start_s = float(time_s[first])
        duration = (end - first) / MOCAP_FRAME_RATE_HZ
        in_window = time_s[end - 1] >= window[0] and start_s <= window[1]
        at_edge = first == 0 or end == len(lost)
        if in_window and (duration > max_gap_s or at_edge):
            raise MooreFileError(mocap.path, name, f"is lost for {duration:.2f} s from "
                                 f"{start_s:.2f} s", f"gaps of at most {max_gap_s:g} s "
                                 "with samples on both sides (or a larger max gap)")
        if in_window:
            gaps.append(MarkerGap(name, start_s, duration))
    if lost.any():
        if (~lost).sum() < 4:
            raise MooreFileError(mocap.path, name, "has fewer than 4 samples in the window",
                                 "a tracked marker")
        spline = CubicSpline(time_s[~lost], xyz[~lost], axis=0)
        xyz = xyz.copy()
        xyz[lost] = spline(time_s[lost])
    return xyz, gaps


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def coordinates_from_markers(points: dict[str, np.ndarray]) -> np.ndarray:
    """q (n × 9, model order) from sagittal marker positions (name → n × 2 of model x, z)."""
    def mid(landmark):
        return (points[marker_name("r", landmark)] + points[marker_name("l", landmark)]) / 2

    def line(a, b):
        return b - a

    hip, shoulder = mid("hip"), mid("shoulder")
    trunk_line = line(hip, shoulder)
    trunk = np.arctan2(trunk_line[:, 0], trunk_line[:, 1])
    q = np.zeros((len(hip), 9))
    q[:, 0], q[:, 1], q[:, 2] = hip[:, 0], hip[:, 1], trunk
    for side, column in (("r", 3), ("l", 6)):
        def p(landmark, side=side):
            return points[marker_name(side, landmark)]

        thigh, shank = line(p("hip"), p("knee")), line(p("knee"), p("ankle"))
        foot = line(p("heel"), p("toe"))
        thigh_pitch = np.arctan2(-thigh[:, 0], -thigh[:, 1])  # downward segment, about +y
        shank_pitch = np.arctan2(-shank[:, 0], -shank[:, 1])
        foot_pitch = np.arctan2(-foot[:, 1], foot[:, 0])      # forward-pointing foot line
        q[:, column] = _wrap(trunk - thigh_pitch)
        q[:, column + 1] = _wrap(shank_pitch - thigh_pitch)
        q[:, column + 2] = _wrap(foot_pitch - shank_pitch)
    return q


def _window(frame_s: np.ndarray, event_start: float, event_end: float, start_s: float,
            duration_s: float | None, rate_hz: float, label: str) -> np.ndarray:
    """The output grid: from the mocap frame nearest to event start + ``start_s``."""
    length = event_end - event_start
    check_number("start_s", start_s, 0.0, max(length, 0.0), "s after the event starts")
    first = frame_s[int(np.argmin(np.abs(frame_s - (event_start + start_s))))]
    end = event_end if duration_s is None else first + duration_s
    if end > event_end + 1e-6:
        raise InputError("duration_s", f"the window ends at {end:.2f} s, after event {label} "
                         f"ends at {event_end:.2f} s", f"at most {event_end - first:.2f} s")
    nodes = int(np.floor((end - first) * rate_hz + 1e-6)) + 1
    if nodes < 3:
        raise InputError("duration_s", f"the window holds {nodes} samples", "at least 3")
    return first + np.arange(nodes) / rate_hz


def read_moore_trial(folder: str | Path, event: str = "Longitudinal Perturbation",
                     start_s: float = 0.0, duration_s: float | None = None,
                     sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                     max_gap_s: float = DEFAULT_MAX_GAP_S,
                     marker_lowpass_hz: float | None = None,
                     event_threshold_n: float | None = None,
                     event_lowpass_hz: float | None = None) -> MooreImport:
    """Read the trial folder ``folder`` (see the module docstring) into a :class:`Trial`.

    ``event``: a letter (``"D"``) or a name (``"Longitudinal Perturbation"``); ``start_s``
    (s after the event starts) and ``duration_s`` (s, default to the event's end) pick the
    window; ``sample_rate_hz``: the output grid; ``max_gap_s``: the longest marker gap filled;
    ``marker_lowpass_hz``: low-pass the markers first (None: no filter);
    ``event_threshold_n`` (N; None: 0.05 body weights) and ``event_lowpass_hz`` (None: no
    filter): the gait-event detection.
    """
    rate = check_number("sample_rate_hz", sample_rate_hz, 1.0, MOCAP_FRAME_RATE_HZ, "Hz")
    check_number("max_gap_s", max_gap_s, 0.0, 10.0, "s")
    if event_threshold_n is not None:
        check_number("event_threshold_n", event_threshold_n, 1.0, 1000.0, "N")
    if duration_s is not None:
        check_number("duration_s", duration_s, 2.0 / rate, 3600.0, "s")
    mocap_path, record_path, meta_path = find_trial_files(folder)
    meta = read_meta(meta_path)
    record = read_record(record_path)
    mocap = read_mocap(mocap_path, MARKERS_READ)
    label, index = _event_window(meta, record, event)

    columns = mocap.columns
    frame_s = (columns["FrameNumber"] - columns["FrameNumber"][0]) / MOCAP_FRAME_RATE_HZ
    stamps = columns["TimeStamp"]

    def to_frame_time(dflow_s):
        return np.interp(dflow_s, stamps, frame_s)

    def nearest_frame(dflow_s):  # events snap to mocap frames
        return float(frame_s[int(np.argmin(np.abs(frame_s - to_frame_time(dflow_s))))])

    event_start = nearest_frame(record.events[index].time_s)
    later = [e.time_s for e in record.events[index + 1:]]
    event_end = nearest_frame(later[0]) if later else float(frame_s[-1])
    grid = _window(frame_s, event_start, event_end, start_s, duration_s, rate, label)

    # Work on a uniform 100-Hz grid around the window (dropped frames interpolated).
    low = max(frame_s[0], grid[0] - MARGIN_S)
    high = min(frame_s[-1], grid[-1] + MARGIN_S)
    keep = (frame_s >= low - 1e-9) & (frame_s <= high + 1e-9)
    uniform = np.arange(round(low * MOCAP_FRAME_RATE_HZ),
                        round(high * MOCAP_FRAME_RATE_HZ) + 1) / MOCAP_FRAME_RATE_HZ
    window = (float(grid[0]), float(grid[-1]))
    points, gaps = {}, []
    for name in MARKERS_READ:
        xyz = np.column_stack([columns[f"{name}.Pos{a}"][keep] for a in "XYZ"])
        xyz, found = _filled_marker(mocap, name, frame_s[keep], xyz,
                                    meta.repeats_lost_markers, window, max_gap_s)
        gaps += found
        sagittal = np.column_stack([-xyz[:, 2], xyz[:, 1]])  # model x = −Z, z = Y
        sagittal = np.column_stack([np.interp(uniform, frame_s[keep], c) for c in sagittal.T])
        if marker_lowpass_hz is not None:
            sagittal = lowpass(sagittal, MOCAP_FRAME_RATE_HZ, marker_lowpass_hz)
        points[name] = np.column_stack([np.interp(grid, uniform, c) for c in sagittal.T])
    q = coordinates_from_markers(points)

    events = _plate_events(mocap, frame_s, keep, uniform, meta.participant.mass_kg, grid,
                           event_threshold_n, event_lowpass_hz)
    record_s = to_frame_time(record.time_s)
    belt = np.interp(grid, record_s, (record.left_belt_mps + record.right_belt_mps) / 2)
    inside = (record_s >= grid[0]) & (record_s <= grid[-1])
    difference = float(np.max(np.abs(record.left_belt_mps - record.right_belt_mps)[inside],
                              initial=0.0))
    trial = Trial(meta.participant, grid, belt, q, events,
                  name=f"moore_T{mocap_path.stem.removeprefix('mocap-')}_{label[0]}")
    span = stamps[-1] - stamps[0]
    return MooreImport(trial, meta, label, window, (len(stamps) - 1) / span,
                       (len(record.time_s) - 1) / (record.time_s[-1] - record.time_s[0]),
                       tuple(gaps), difference)


def _plate_events(mocap: Mocap, frame_s: np.ndarray, keep: np.ndarray, uniform: np.ndarray,
                  mass_kg: float, grid: np.ndarray, threshold_n: float | None,
                  cutoff_hz: float | None) -> dict[str, GaitEvents]:
    """Heel strikes and toe-offs from each plate's vertical force (low-pass, threshold)."""
    weight = mass_kg * GRAVITY_MPS2
    forces = np.zeros((8, len(uniform)))  # pinid's GRF layout: heel rows carry each plate
    for side, row in (("r", 1), ("l", 5)):
        vertical = np.interp(uniform, frame_s[keep],
                             mocap.columns[f"{FORCE_PLATES[side]}.ForY"][keep])
        forces[row] = vertical if cutoff_hz is None else lowpass(
            vertical[:, None], MOCAP_FRAME_RATE_HZ, cutoff_hz)[:, 0]
    threshold_bw = CONTACT_THRESHOLD_BW if threshold_n is None else threshold_n / weight
    detected = gait_events(uniform, forces, weight, threshold_bw=threshold_bw)
    inside = {side: GaitEvents(*(times[(times >= grid[0]) & (times <= grid[-1])]
                                 for times in (e.heel_strike_s, e.toe_off_s)))
              for side, e in detected.items()}
    return inside
