"""Write any pinid trial, synthetic ones included, as a Moore (2015) trial folder.

:func:`export_moore_trial` writes ``T020/mocap-020.txt``, ``record-020.txt`` and
``meta-020.yml`` in the format of :mod:`pinid.io.moore_files`, in the real column order:

- time: frames at 100 Hz over the trial; ``FrameNumber`` counts from
  :data:`FIRST_FRAME`; ``TimeStamp`` is a D-Flow clock that starts at
  :data:`DFLOW_CLOCK_START_S`, runs :data:`DFLOW_CLOCK_DRIFT` fast and jitters by up to
  :data:`TIMESTAMP_JITTER_S` (so a reader must take time from the frame numbers);
- markers: the trial's coordinates, linearly interpolated onto the frames, through the model's
  forward kinematics (Pinocchio, :func:`pinid.bridge.build_functions`) with the offsets of
  :func:`marker_offsets` on the segments, plus white noise of ``marker_noise_m`` on every axis.
  Lost-marker gaps can be written in either D-Flow convention;
- force plates (FP1 left, FP2 right): the model's heel + toe contact forces of each foot — the
  synthetic trial's stored true forces (``truth["grf"]``), or else
  :attr:`GaitModel.contact_forces` of the trial's motion — interpolated onto the frames. The
  force is the ground's reaction on the foot in lab axes (``ForY`` up, ``ForZ`` = −forward
  friction, ``ForX`` 0: the model is planar), the centre of pressure the load-weighted heel
  and toe position on the plate surface (Y = 0; all zero while unloaded), the moment about the
  lab origin; ``Channel1–12.Anlg`` are the two plates' six load channels in volts
  (:data:`ANALOG_V_PER_N`, :data:`ANALOG_V_PER_NM`);
- record: both belt speeds at a variable rate (:data:`RECORD_INTERVAL_S`) with a row at every
  event start and the event blocks after it;
- meta: the participant's mass, height and sex, the nominal speed (mean belt speed to 0.1 m/s),
  the D-Flow version, the marker set and the events.

Lab axes from model axes (x forward, y left, z up): X = −y, Y = z, Z = −x.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..anthropometry import Participant
from ..bridge import build_functions
from ..errors import InputError, check_number
from ..io.atomic import write_text_atomic
from ..model import GaitModel
from ..trial import Trial
from ..urdf import urdf_string
from .moore_files import (
    FORCE_PLATE_FIELDS,
    FORCE_PLATES,
    FULL_MARKER_SET,
    LAST_REPEATING_DFLOW,
    LOWER_MARKER_SET,
    MOCAP_FRAME_RATE_HZ,
    STANDARD_EVENTS,
    parse_dflow_version,
)

FIRST_FRAME = 1000
DFLOW_CLOCK_START_S = 305.0
DFLOW_CLOCK_DRIFT = 2e-4
"""The D-Flow clock gains 0.2 ms per second on the camera frames."""
TIMESTAMP_JITTER_S = 0.001
RECORD_INTERVAL_S = (0.004, 0.016)
"""Uniform range of the record file's row intervals (s): a variable rate near 100 Hz."""
DEFAULT_MARKER_NOISE_M = 0.0005
DEFAULT_DFLOW_VERSION = "3.16.2"
MARKER_HEIGHT_M = 0.025
"""Height of the heel, toe and metatarsal markers above the sole (m): the HEE → MT5 line is
parallel to the sole, so it gives the foot's pitch."""
LEG_LATERAL_M = 0.09
"""Lateral distance of each leg's joint centres from the mid-plane (m)."""
ANALOG_V_PER_N = 1e-3
ANALOG_V_PER_NM = 1e-2
UNLOADED_N = 1.0
"""Below this vertical load (N) a plate's centre of pressure is written as zero."""
SEGMENT_FRAMES: tuple[str, ...] = ("hat", "r_thigh", "r_shank", "r_foot", "l_thigh",
                                   "l_shank", "l_foot", "r_heel", "r_toe", "l_heel", "l_toe")


def marker_offsets(participant: Participant) -> dict[str, tuple[str, tuple[float, float, float]]]:
    """Marker → (segment frame, offset (x, y, z) in m in that frame at q = 0).

    Frames are at the proximal joint (the HAT's at the hip), x forward, y left, z up. The
    markers the reader uses sit on the segment lines: GTRO at the hip, LEK at the knee, LM at
    the ankle (all displaced laterally only), SHO at the top of the trunk, HEE and MT5
    :data:`MARKER_HEIGHT_M` above the heel and 70 % of the way to the toe. The other markers
    (head, arms, trunk, pelvis) ride on the HAT; the model has no arms or head.
    """
    trunk = participant.segment_length_m("trunk")
    thigh, shank = participant.segment_length_m("thigh"), participant.segment_length_m("shank")
    foot = participant.foot_geometry()
    sole = -foot.ankle_height_m + MARKER_HEIGHT_M
    offsets = {"C7": ("hat", (-0.06, 0.0, trunk + 0.03)),
               "T10": ("hat", (-0.11, 0.0, 0.55 * trunk)),
               "CLAV": ("hat", (0.07, 0.0, trunk - 0.02)),
               "STRN": ("hat", (0.11, 0.0, 0.72 * trunk)),
               "SACR": ("hat", (-0.11, 0.0, 0.05))}
    leg = LEG_LATERAL_M
    for prefix, side, sign in (("L", "l", 1.0), ("R", "r", -1.0)):
        def put(stem, frame, x, y, z, prefix=prefix, sign=sign):
            offsets[prefix + stem] = (frame, (x, sign * y, z))

        put("FHD", "hat", 0.08, 0.06, trunk + 0.20)
        put("BHD", "hat", -0.08, 0.06, trunk + 0.18)
        put("ASI", "hat", 0.10, 0.12, 0.08)
        put("SHO", "hat", 0.0, 0.19, trunk)
        for stem, x, y, dz in (("UPA", 0.0, 0.21, 0.15), ("ELB", -0.03, 0.22, 0.30),
                               ("FRM", 0.0, 0.22, 0.42), ("WRA", 0.02, 0.23, 0.55),
                               ("WRB", -0.02, 0.21, 0.55), ("FIN", 0.02, 0.22, 0.65)):
            put(stem, "hat", x, y, trunk - dz)
        put("GTRO", f"{side}_thigh", 0.0, leg + 0.08, 0.0)
        put("THI", f"{side}_thigh", 0.04, leg + 0.07, -0.5 * thigh)
        put("LEK", f"{side}_shank", 0.0, leg + 0.05, 0.0)
        put("MEK", f"{side}_shank", 0.0, leg - 0.05, 0.0)
        put("TIB", f"{side}_shank", 0.04, leg + 0.03, -0.5 * shank)
        put("LM", f"{side}_foot", 0.0, leg + 0.035, 0.0)
        put("MM", f"{side}_foot", 0.0, leg - 0.035, 0.0)
        put("HEE", f"{side}_foot", foot.heel_x_m, leg, sole)
        put("MT5", f"{side}_foot", 0.7 * foot.toe_x_m, leg + 0.04, sole)
        put("MT1", f"{side}_foot", 0.75 * foot.toe_x_m, leg - 0.03, sole)
        put("TOE", f"{side}_foot", foot.toe_x_m, leg, sole)
    return offsets


@dataclass(frozen=True)
class MooreExport:
    """The folder written and its three files."""

    folder: Path
    mocap: Path
    record: Path
    meta: Path


def _frame_positions(participant: Participant, q: np.ndarray) -> dict[str, np.ndarray]:
    """Frame → (n × 3 origin, n × 3 × 3 rotation) in model axes, by the bridge's kinematics."""
    functions = build_functions(urdf_string(participant), SEGMENT_FRAMES)
    n, frames = len(q), len(SEGMENT_FRAMES)
    origins = np.array(functions.frame_translation.map(n)(q.T)).reshape(3, n, frames)
    rotations = np.array(functions.frame_rotation.map(n)(q.T)).reshape(3, n, frames, 3)
    return {name: (origins[:, :, k].T, rotations[:, :, k, :].transpose(1, 0, 2))
            for k, name in enumerate(SEGMENT_FRAMES)}


def _to_lab(points: np.ndarray) -> np.ndarray:
    """Model (x forward, y left, z up) → lab (X right, Y up, Z backward), n × 3."""
    return np.column_stack([-points[:, 1], points[:, 2], -points[:, 0]])


def _markers(participant: Participant, frames: dict, names: Sequence[str]) -> np.ndarray:
    offsets = marker_offsets(participant)
    columns = []
    for name in names:
        frame, offset = offsets[name]
        origin, rotation = frames[frame]
        columns.append(_to_lab(origin + rotation @ np.asarray(offset)))
    return np.hstack(columns)


def _contact_forces(trial: Trial, time_s: np.ndarray, model) -> np.ndarray:
    """Contact forces (n × 8: heel/toe F_x, F_z, right then left; N) at ``time_s``."""
    stored = (trial.truth or {}).get("grf")
    if stored is not None:
        source_t = np.asarray(stored["time_s"], float)
        forces = np.asarray(stored["forces"], float)
    else:
        model = model or GaitModel.from_participant(trial.participant)
        v = np.gradient(trial.q, trial.time_s, axis=0)
        n = len(trial.time_s)
        mapped = model.contact_forces.map(n)(trial.q.T, v.T, trial.belt_speed_mps[None, :])
        forces = np.array(mapped).reshape(2, n, 4).transpose(1, 2, 0).reshape(n, 8)
        source_t = trial.time_s
    return np.column_stack([np.interp(time_s, source_t, f) for f in forces.T])


def _force_plates(forces: np.ndarray, frames: dict) -> np.ndarray:
    """FP1 then FP2 columns (Cop, For, Mom; lab axes) and the 12 analog channels."""
    plates, analog = [], []
    for side in ("l", "r"):
        base = 0 if side == "r" else 4
        heel_z, toe_z = forces[:, base + 1], forces[:, base + 3]
        vertical = heel_z + toe_z
        forward = forces[:, base] + forces[:, base + 2]
        heel_x, toe_x = frames[f"{side}_heel"][0][:, 0], frames[f"{side}_toe"][0][:, 0]
        loaded = vertical > UNLOADED_N
        centre = np.where(loaded, (heel_z * heel_x + toe_z * toe_x) / np.where(
            loaded, vertical, 1.0), 0.0)
        lateral = LEG_LATERAL_M if side == "l" else -LEG_LATERAL_M  # model y of the foot
        cop_x = np.where(loaded, -lateral, 0.0)
        cop_z = -centre
        force_z = -forward
        moment = np.column_stack([-cop_z * vertical, -cop_x * force_z, cop_x * vertical])
        force = np.column_stack([np.zeros_like(vertical), vertical, force_z])
        plates.append(np.column_stack([cop_x, np.zeros_like(cop_x), cop_z, force, moment]))
        analog.append(np.column_stack([force * ANALOG_V_PER_N, moment * ANALOG_V_PER_NM]))
    return np.hstack(plates + analog)


def _check_gaps(gaps, names: Sequence[str], duration_s: float) -> None:
    for marker, start, length in gaps:
        if marker not in names:
            raise InputError("gaps", f"marker {marker!r} is not in the marker set",
                             ", ".join(names))
        check_number("gaps.start_s", start, 0.0, duration_s, "s")
        check_number("gaps.duration_s", length, 0.0, duration_s, "s")


def _write_gaps(markers: np.ndarray, frame_s: np.ndarray, names: Sequence[str], gaps,
                repeats: bool) -> None:
    """Overwrite the lost samples in place, as D-Flow writes them (repeat or zeros)."""
    for marker, start, length in gaps:
        column = 3 * list(names).index(marker)
        lost = np.flatnonzero((frame_s >= start - 1e-9) & (frame_s < start + length - 1e-9))
        for k in lost:
            previous = markers[k - 1, column:column + 3] if k > 0 else 0.0
            markers[k, column:column + 3] = previous if repeats else 0.0


def _table(header: Sequence[str], values: np.ndarray) -> str:
    buffer = io.StringIO()
    np.savetxt(buffer, values, fmt="%1.6f", delimiter="\t", header="\t".join(header),
               comments="")
    return buffer.getvalue()


def _record(trial: Trial, events, clock, rng: np.random.Generator) -> str:
    """The record file: belt speeds at a variable rate, a row and a block at each event."""
    duration = trial.duration_s
    steps = rng.uniform(*RECORD_INTERVAL_S, size=int(duration / RECORD_INTERVAL_S[0]) + 2)
    times = np.concatenate([[0.0], np.cumsum(steps)])
    times = np.union1d(times[times < duration], [duration, *(start for _, _, start in events)])
    belt = np.interp(times, trial.time_s - trial.time_s[0], trial.belt_speed_mps)
    lines = ["Time\tLeftBeltSpeed\tRightBeltSpeed"]
    starts = {float(start): letter for letter, _, start in events}
    for t, speed in zip(times, belt, strict=True):
        lines.append(f"{clock(t):1.6f}\t{speed:1.6f}\t{speed:1.6f}")
        if float(t) in starts:
            lines += ["#", f"# EVENT {starts[float(t)]} - COUNT 1", "#"]
    return "\n".join(lines) + "\n"


def _meta(trial: Trial, trial_id: int, dflow_version: str, marker_set: str, events,
          age_years: float | None, files: dict[str, str]) -> str:
    import yaml

    p = trial.participant
    data = {
        "subject": {"id": p.name, "age": age_years, "mass": p.mass_kg, "mass-units": "kg",
                    "height": p.height_m, "height-units": "m", "gender": p.sex},
        "trial": {"id": trial_id,
                  "nominal-speed": round(float(np.mean(trial.belt_speed_mps)), 1),
                  "nominal-speed-units": "m/s", "dflow-version": dflow_version,
                  "marker-set": marker_set,
                  "events": {letter: name for letter, name, _ in events},
                  "files": files,
                  "notes": f"written by pinid export moore from trial {trial.name}"},
    }
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


def _check_events(events, duration_s: float):
    events = [(str(letter), str(name), float(start)) for letter, name, start in events]
    if not events:
        raise InputError("events", "is empty", "at least one (letter, name, start_s)")
    starts = [start for _, _, start in events]
    if starts != sorted(starts) or len(set(starts)) != len(starts):
        raise InputError("events", "start times are not strictly increasing", "sorted starts")
    for letter, _, start in events:
        check_number(f"events.{letter}", start, 0.0, duration_s, "s after the trial starts")
    return events


def export_moore_trial(
    trial: Trial,
    out_dir: str | Path,
    trial_id: int = 20,
    marker_set: str = "full",
    dflow_version: str = DEFAULT_DFLOW_VERSION,
    marker_noise_m: float = DEFAULT_MARKER_NOISE_M,
    seed: int = 0,
    events: Sequence[tuple[str, str, float]] = (("D", STANDARD_EVENTS["D"], 0.0),),
    gaps: Sequence[tuple[str, float, float]] = (),
    age_years: float | None = None,
    model=None,
) -> MooreExport:
    """Write ``trial`` as ``out_dir/T{trial_id:03d}/`` (see the module docstring).

    ``events``: (letter, name, start in s after the trial starts) in time order; by default
    the whole trial is event D, Longitudinal Perturbation. ``gaps``: (marker, start_s,
    duration_s) where the marker is written as lost, in the convention of ``dflow_version``.
    ``model``: a GaitModel of the participant, used only when the trial stores no contact
    forces (built from the participant if None).
    """
    if not 0 <= trial_id <= 999:
        raise InputError("trial_id", f"{trial_id} is out of range", "0 to 999")
    if marker_set not in ("full", "lower"):
        raise InputError("marker_set", f"{marker_set!r} is unknown", "full or lower")
    check_number("marker_noise_m", marker_noise_m, 0.0, 0.05, "m")
    numbers = parse_dflow_version(dflow_version)
    if not numbers:
        raise InputError("dflow_version", f"{dflow_version!r} has no version number", "3.16.2")
    events = _check_events(events, trial.duration_s)
    names = FULL_MARKER_SET if marker_set == "full" else LOWER_MARKER_SET
    _check_gaps(gaps, names, trial.duration_s)
    rng = np.random.default_rng(seed)

    frame_s = np.arange(int(np.floor(trial.duration_s * MOCAP_FRAME_RATE_HZ + 1e-6)) + 1
                        ) / MOCAP_FRAME_RATE_HZ
    relative = trial.time_s - trial.time_s[0]
    q = np.column_stack([np.interp(frame_s, relative, column) for column in trial.q.T])
    frames = _frame_positions(trial.participant, q)
    markers = _markers(trial.participant, frames, names)
    markers += rng.normal(0.0, marker_noise_m, markers.shape)
    _write_gaps(markers, frame_s, names, gaps, numbers <= LAST_REPEATING_DFLOW)
    forces = _contact_forces(trial, frame_s + trial.time_s[0], model)

    def clock(t):
        return DFLOW_CLOCK_START_S + np.asarray(t) * (1.0 + DFLOW_CLOCK_DRIFT)

    stamps = clock(frame_s) + rng.uniform(-TIMESTAMP_JITTER_S, TIMESTAMP_JITTER_S, len(frame_s))
    header = ["TimeStamp", "FrameNumber", *(f"{m}.Pos{a}" for m in names for a in "XYZ"),
              *(f"{FORCE_PLATES[s]}.{f}" for s in ("l", "r") for f in FORCE_PLATE_FIELDS),
              *(f"Channel{k}.Anlg" for k in range(1, 13))]
    table = np.column_stack([stamps, FIRST_FRAME + np.arange(len(frame_s)), markers,
                             _force_plates(forces, frames)])
    folder = Path(out_dir) / f"T{trial_id:03d}"
    files = {kind: f"{kind}-{trial_id:03d}.{'yml' if kind == 'meta' else 'txt'}"
             for kind in ("mocap", "record", "meta")}
    paths = {kind: folder / name for kind, name in files.items()}
    write_text_atomic(paths["mocap"], _table(header, table))
    write_text_atomic(paths["record"], _record(trial, events, clock, rng))
    write_text_atomic(paths["meta"], _meta(trial, trial_id, dflow_version, marker_set, events,
                                           age_years, files))
    return MooreExport(folder, paths["mocap"], paths["record"], paths["meta"])
