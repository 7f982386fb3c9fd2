"""pinid's trial format: one JSON file, readable without pinid.

Layout (all SI: s, m, m/s, rad)::

    {
      "format": "pinid-trial", "version": 1,
      "participant": {"name": "F1", "sex": "female", "height_m": 1.72, "mass_kg": 64.5,
                      "segment_lengths_m": {}},
      "columns": {"time_s": [...], "belt_speed_mps": [...],
                  "pelvis_x_m": [...], "pelvis_z_m": [...], "trunk_rad": [...],
                  "r_hip_rad": [...], "r_knee_rad": [...], "r_ankle_rad": [...],
                  "l_hip_rad": [...], "l_knee_rad": [...], "l_ankle_rad": [...]},
      "events": {"r": {"heel_strike_s": [...], "toe_off_s": [...]},
                 "l": {"heel_strike_s": [...], "toe_off_s": [...]}},
      "truth": {...},           # synthetic trials only: gains, noise, seed, clean motion
      "unmeasured": ["trunk"]   # optional: coordinates the data lack (their columns absent)
    }

Angles follow :mod:`pinid.conventions` (hip flexion, knee flexion, ankle plantarflexion
positive). ``pelvis_x_m`` is in the treadmill frame (the belt surface moves at −belt speed).
Samples lie on a uniform grid (``pinid synth`` writes 50 Hz); each leg's events alternate.
A coordinate the data lack (``"unmeasured"``; the trunk angle of a table of joint angles, say)
has no column in the file. In memory its column holds :data:`UNMEASURED_FILL_RAD` (upright), a
start for the solver only: the identification neither tracks it nor scores it.
Loading refuses anything else with a :class:`~pinid.errors.TrialFormatError` naming the field
(:func:`validate_trial_arrays`, :func:`check_trial_ranges`, :func:`trial_from_dict`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .anthropometry import Participant, check_name
from .conventions import COORDINATES, SIDES
from .errors import InputError, PathError, TrialFormatError, check_integer, check_number
from .gains import GAIN_NAMES, Gains
from .io.atomic import write_text_atomic
from .io.jsonfile import read_json
from .io.paths import check_output_file
from .urdf import JOINT_LIMITS_RAD, PELVIS_X_RANGE_M, PELVIS_Z_RANGE_M

FORMAT_NAME = "pinid-trial"
FORMAT_VERSION = 1
COORDINATE_COLUMNS: tuple[str, ...] = tuple(
    f"{name}_m" if name.startswith("pelvis") else f"{name}_rad" for name in COORDINATES
)
REQUIRED_COLUMNS: tuple[str, ...] = ("time_s", "belt_speed_mps", *COORDINATE_COLUMNS)
EVENT_KINDS: tuple[str, ...] = ("heel_strike_s", "toe_off_s")
TOP_LEVEL_FIELDS: tuple[str, ...] = ("format", "version", "name", "participant", "columns",
                                     "events", "truth", "unmeasured")
UNMEASURABLE: tuple[str, ...] = ("trunk",)
"""Coordinates a trial may lack: the pelvis position is needed for the start and the leg
angles are what the identification fits."""
UNMEASURED_FILL_RAD = 0.0
"""Value held in memory for an unmeasured angle (upright): the solver's start, never data."""

SAMPLE_RATE_RANGE_HZ = (20.0, 200.0)
"""Accepted sample rates: the collocation puts one node per sample (50 Hz, the gait paper's and
``pinid synth``'s rate, gives 501 nodes for 10 s); time in ms (0.05 Hz) or min is far outside."""
GRID_TOLERANCE = 0.1
"""Samples may sit at most this fraction of a step off the uniform grid."""
MAX_DURATION_S = 3600.0
BELT_SPEED_RANGE_MPS = (0.0, 3.0)
"""Treadmill belt speed: forward (the belt surface moves backward), at most a fast run."""
ANGLE_MARGIN_RAD = 1.0
"""Measured angles may exceed the URDF's joint limits (:data:`pinid.urdf.JOINT_LIMITS_RAD`)
by this much (noise, marker error); angles in degrees or wrapped by 2π fall far outside."""
COORDINATE_RANGES: tuple[tuple[float, float], ...] = (
    PELVIS_X_RANGE_M, PELVIS_Z_RANGE_M,
    *((low - ANGLE_MARGIN_RAD, high + ANGLE_MARGIN_RAD)
      for joint in ("trunk", "hip", "knee", "ankle", "hip", "knee", "ankle")
      for low, high in (JOINT_LIMITS_RAD[joint],)),
)


@dataclass(frozen=True)
class GaitEvents:
    """Heel-strike and toe-off times (s) of one leg, each sorted ascending."""

    heel_strike_s: np.ndarray
    toe_off_s: np.ndarray


@dataclass(frozen=True)
class Trial:
    """A walking trial: time (s), belt speed (m/s), q (n × 9, model order), events, metadata.

    ``truth`` holds, for synthetic trials, what made the data (gains, noise, seed, the clean
    motion); it is empty for measured trials.
    """

    participant: Participant
    time_s: np.ndarray
    belt_speed_mps: np.ndarray
    q: np.ndarray
    events: dict[str, GaitEvents]
    truth: dict[str, Any] = field(default_factory=dict)
    name: str = "trial"
    unmeasured: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        validate_trial_arrays(self.time_s, self.belt_speed_mps, self.q, self.events)
        object.__setattr__(self, "unmeasured", check_unmeasured(self.unmeasured))

    @property
    def measured_rows(self) -> tuple[int, ...]:
        """Rows of q that hold data (all but :attr:`unmeasured`)."""
        return tuple(i for i, name in enumerate(COORDINATES) if name not in self.unmeasured)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def sample_rate_hz(self) -> float:
        return (len(self.time_s) - 1) / self.duration_s

    def column(self, name: str) -> np.ndarray:
        """One coordinate by its model name (``"r_knee"``) or column name (``"r_knee_rad"``)."""
        stem = name.removesuffix("_rad").removesuffix("_m")
        if stem not in COORDINATES:
            raise InputError("column", f"unknown column {name!r}", ", ".join(COORDINATES))
        return self.q[:, COORDINATES.index(stem)]

    def to_dict(self) -> dict[str, Any]:
        p = self.participant
        columns = {"time_s": self.time_s, "belt_speed_mps": self.belt_speed_mps}
        columns |= {c: self.q[:, i] for i, c in enumerate(COORDINATE_COLUMNS)
                    if COORDINATES[i] not in self.unmeasured}
        extra = {"unmeasured": list(self.unmeasured)} if self.unmeasured else {}
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "name": self.name,
            "participant": p.to_dict(),
            "columns": {k: np.asarray(v, float).tolist() for k, v in columns.items()},
            "events": {side: {"heel_strike_s": e.heel_strike_s.tolist(),
                              "toe_off_s": e.toe_off_s.tolist()}
                       for side, e in self.events.items()},
            "truth": _jsonable(self.truth),
            **extra,
        }


def check_unmeasured(names: Any) -> tuple[str, ...]:
    """``names`` as a tuple of distinct coordinates that a trial may lack."""
    if isinstance(names, str) or not isinstance(names, list | tuple):
        raise TrialFormatError("unmeasured", f"is {_kind(names)}", "a list of coordinate names")
    for name in names:
        if name not in UNMEASURABLE:
            raise TrialFormatError("unmeasured", f"{name!r} cannot be unmeasured",
                                   "a subset of " + ", ".join(UNMEASURABLE))
    if len(set(names)) != len(names):
        raise TrialFormatError("unmeasured", "names a coordinate twice", "distinct names")
    return tuple(names)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def validate_trial_arrays(time_s, belt_speed_mps, q, events) -> None:
    """Raise :class:`TrialFormatError` unless the arrays make a trial pinid can use.

    Checks shapes, finiteness, a strictly increasing uniform time grid (phases map events to
    nodes by the first step) at 20–200 Hz (:data:`SAMPLE_RATE_RANGE_HZ`), and each leg's
    events: 1-D, finite, inside the trial, strictly increasing, heel strikes and toe-offs
    alternating (no time both).
    """
    time_s = _array("time_s", time_s)
    if time_s.ndim != 1 or len(time_s) < 3:
        raise TrialFormatError("time_s", f"has shape {time_s.shape}", "at least 3 samples")
    n = len(time_s)
    for name, values, shape in (("belt_speed_mps", belt_speed_mps, (n,)), ("q", q, (n, 9))):
        values = _array(name, values)
        if values.shape != shape:
            raise TrialFormatError(name, f"has shape {values.shape}", f"shape {shape}")
    for name, values in (("time_s", time_s), ("belt_speed_mps", belt_speed_mps)):
        _check_finite(name, np.asarray(values, float))
    q = np.asarray(q, float)
    for i, column in enumerate(COORDINATE_COLUMNS):
        _check_finite(column, q[:, i])
    steps = np.diff(time_s)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise TrialFormatError("time_s", f"does not increase at sample {i + 1} "
                               f"({time_s[i]:g} → {time_s[i + 1]:g} s)", "strictly increasing")
    step = (time_s[-1] - time_s[0]) / (n - 1)
    off_grid = np.abs(time_s - (time_s[0] + step * np.arange(n))) > GRID_TOLERANCE * step
    if np.any(off_grid):
        raise TrialFormatError("time_s", f"sample {int(np.argmax(off_grid))} is off the uniform "
                               f"grid of {step:g} s", "equally spaced samples")
    check_number("time_s", 1.0 / step, *SAMPLE_RATE_RANGE_HZ, "Hz (sample rate; time in s)",
                 TrialFormatError)
    if not isinstance(events, dict):
        raise TrialFormatError("events", f"{type(events).__name__} is not a mapping",
                               "events for legs r and l")
    for side in SIDES:
        if side not in events:
            raise TrialFormatError(f"events.{side}", "is missing", "events for legs r and l")
        _check_leg_events(side, events[side], time_s[0], time_s[-1])


def _array(name: str, values: Any) -> np.ndarray:
    try:
        return np.asarray(values, float)
    except (TypeError, ValueError):
        raise TrialFormatError(name, "holds non-numbers or ragged rows", "numbers") from None


def _check_leg_events(side: str, leg: Any, start_s: float, end_s: float) -> None:
    if not isinstance(leg, GaitEvents):
        raise TrialFormatError(f"events.{side}", f"{type(leg).__name__} is not GaitEvents",
                               "heel_strike_s and toe_off_s")
    times = {}
    for kind in EVENT_KINDS:
        label = f"events.{side}.{kind}"
        values = _array(label, getattr(leg, kind))
        if values.ndim != 1:
            raise TrialFormatError(label, f"has shape {values.shape}", "a flat list of times")
        _check_finite(label, values)
        outside = (values < start_s) | (values > end_s)
        if np.any(outside):
            raise TrialFormatError(label, f"{values[outside][0]:g} s is outside the trial",
                                   f"{start_s:g} to {end_s:g} s")
        if np.any(np.diff(values) <= 0):
            raise TrialFormatError(label, "is not strictly increasing", "sorted times")
        times[kind] = values
    both = np.intersect1d(times["heel_strike_s"], times["toe_off_s"])
    if both.size:
        raise TrialFormatError(f"events.{side}", f"{both[0]:g} s is both a heel strike and a "
                               "toe-off", "distinct times")
    order = sorted([(t, True) for t in times["heel_strike_s"]]
                   + [(t, False) for t in times["toe_off_s"]])
    for (t0, strike0), (t1, strike1) in zip(order, order[1:], strict=False):
        if strike0 == strike1:
            kind = "heel strikes" if strike0 else "toe-offs"
            raise TrialFormatError(f"events.{side}", f"two {kind} ({t0:g} and {t1:g} s) "
                                   "without the other event between", "alternating events")


def _check_finite(name: str, values: np.ndarray) -> None:
    bad = ~np.isfinite(values)
    if np.any(bad):
        raise TrialFormatError(name, f"has a non-finite value at sample {int(np.argmax(bad))}",
                               "finite numbers")


def check_trial_ranges(trial: Trial) -> None:
    """Raise :class:`TrialFormatError` unless a trial's values are physically plausible.

    Checked on every file load (:func:`trial_from_dict`): the duration, the belt
    speed (:data:`BELT_SPEED_RANGE_MPS`), pelvis x and height (the URDF's joint ranges, height
    above the ground), the angles (the URDF's joint limits widened by
    :data:`ANGLE_MARGIN_RAD`; angles in degrees are far outside) and at least one event per leg.
    """
    check_number("time_s", trial.duration_s, 0.0, MAX_DURATION_S, "s (duration)",
                 TrialFormatError)
    _check_range("belt_speed_mps", trial.belt_speed_mps, BELT_SPEED_RANGE_MPS, "m/s")
    for column, (low, high) in zip(COORDINATE_COLUMNS, COORDINATE_RANGES, strict=True):
        values = trial.q[:, COORDINATE_COLUMNS.index(column)]
        if column == "pelvis_z_m" and np.any(values <= 0):
            raise TrialFormatError(column, f"{values.min():g} m is not above the ground",
                                   f"0 < {column} <= {high:g} m")
        _check_range(column, values, (low, high), "m" if column.endswith("_m") else "rad")
    for side in SIDES:
        leg = trial.events[side]
        if leg.heel_strike_s.size + leg.toe_off_s.size == 0:
            raise TrialFormatError(f"events.{side}", "has no event", "at least one heel strike "
                                   "or toe-off per leg (a walking trial)")


def _check_range(field: str, values: np.ndarray, bounds: tuple[float, float], unit: str) -> None:
    low, high = bounds
    bad = (values < low) | (values > high)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise TrialFormatError(field, f"{values[i]:g} {unit} at sample {i} is out of range",
                               f"{low:g} to {high:g} {unit}")


def _kind(value: Any) -> str:
    """How a JSON value reads in a message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "an object"
    return repr(value)


def _numbers(field: str, values: Any, what: str = "a list of numbers") -> np.ndarray:
    """A JSON list of numbers as a float array; anything else (nested, str, bool, null) fails."""
    if not isinstance(values, list):
        raise TrialFormatError(field, f"is {_kind(values)}", what)
    bad = next((i for i, v in enumerate(values) if type(v) not in (int, float)), None)
    if bad is not None:
        raise TrialFormatError(field, f"sample {bad} is {_kind(values[bad])}", what)
    return np.array(values, float)


def _matrix(field: str, rows: Any, width: int, count: int) -> np.ndarray:
    """A JSON list of ``count`` rows of ``width`` numbers as a finite float array."""
    what = f"{count} rows of {width} numbers"
    if not isinstance(rows, list) or len(rows) != count:
        size = f"{len(rows)} rows" if isinstance(rows, list) else _kind(rows)
        raise TrialFormatError(field, f"is {size}", what)
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != width:
            size = f"has {len(row)} values" if isinstance(row, list) else f"is {_kind(row)}"
            raise TrialFormatError(f"{field}[{i}]", size, what)
        _numbers(f"{field}[{i}]", row, what)
    matrix = np.array(rows, float)
    _check_finite(field, matrix.ravel())
    return matrix


def _check_truth(truth: Any, n: int) -> dict[str, Any]:
    """The ``truth`` block, with the parts pinid reads checked (others are free metadata)."""
    if truth is None:
        return {}
    if not isinstance(truth, dict):
        raise TrialFormatError("truth", f"is {_kind(truth)}", "an object (synthetic trials)")
    if "gains" in truth:
        gains, expected = truth["gains"], "an object of " + ", ".join(GAIN_NAMES)
        if not isinstance(gains, dict):
            raise TrialFormatError("truth.gains", f"is {_kind(gains)}", expected)
        unknown = sorted(set(gains) - set(GAIN_NAMES))
        if unknown:
            raise TrialFormatError("truth.gains", f"has the unknown gain {unknown[0]!r}", expected)
        try:
            Gains(**gains)  # the given ones checked, in any subset
        except InputError as error:
            raise TrialFormatError(f"truth.{error.field}", str(error).split(": ", 1)[1]) \
                from None
    if truth.get("swing_path") is not None:
        _check_swing_path(truth["swing_path"])
    for key, width in (("q", 9), ("v", 9), ("tau", 6)):
        if key in truth:
            _matrix(f"truth.{key}", truth[key], width, n)
    if truth.get("grf") is not None:
        grf = truth["grf"]
        if not isinstance(grf, dict) or set(grf) != {"time_s", "forces"}:
            raise TrialFormatError("truth.grf", "is not {time_s, forces}",
                                   "an object with time_s and forces (n × 8)")
        time_s = _numbers("truth.grf.time_s", grf["time_s"])
        _matrix("truth.grf.forces", grf["forces"], 8, len(time_s))
    if truth.get("contact") is not None:
        _check_contact(truth["contact"])
    if truth.get("noise_deg") is not None:
        check_number("truth.noise_deg", truth["noise_deg"], 0.0, 10.0, "deg", TrialFormatError)
    if truth.get("seed") is not None:
        check_integer("truth.seed", truth["seed"], 0, 2**63 - 1, TrialFormatError)
    return truth


def _check_contact(data: Any) -> None:
    from dataclasses import fields

    from .contact import ContactParameters

    names = [f.name for f in fields(ContactParameters)]
    if not isinstance(data, dict) or set(data) - set(names):
        raise TrialFormatError("truth.contact", f"is {_kind(data)} with unknown fields",
                               "an object of " + ", ".join(names))
    try:
        ContactParameters(**data)
    except InputError as error:
        raise TrialFormatError(f"truth.{error.field}", str(error).split(": ", 1)[1]) from None


def _check_swing_path(data: Any) -> None:
    if not isinstance(data, dict) or set(data) != {"forward", "lift"}:
        raise TrialFormatError("truth.swing_path", f"is {_kind(data)} without exactly forward "
                               "and lift", "an object with forward and lift lists")
    forward = _numbers("truth.swing_path.forward", data["forward"])
    lift = _numbers("truth.swing_path.lift", data["lift"])
    if not 1 <= forward.size <= 12 or lift.size != forward.size:
        raise TrialFormatError("truth.swing_path", f"has {forward.size} forward and {lift.size} "
                               "lift coefficients", "1 to 12 of each, as many lift as forward")
    for part, values, total in (("forward", forward, 1.0), ("lift", lift, 0.0)):
        _check_finite(f"truth.swing_path.{part}", values)
        if abs(values.sum() - total) > 1e-3:
            raise TrialFormatError(f"truth.swing_path.{part}", f"sums to {values.sum():g}",
                                   f"a sum of {total:g} (the path ends at its end point)")


def trial_from_dict(data: Any, source: str = "trial") -> Trial:
    """Build a :class:`Trial` from the parsed JSON, with typed errors for every defect.

    Besides :func:`validate_trial_arrays`, loading checks types (a number is a JSON number,
    never a string or a boolean), unknown top-level fields, the ``truth`` block's parts that
    pinid reads, and :func:`check_trial_ranges`.
    """
    if not isinstance(data, dict) or data.get("format") != FORMAT_NAME:
        raise TrialFormatError("format", f"{source} is not a pinid trial", f'"{FORMAT_NAME}"')
    version = data.get("version")
    if type(version) is not int or version != FORMAT_VERSION:
        raise TrialFormatError("version", f"{version!r} is unsupported", str(FORMAT_VERSION))
    unknown = sorted(set(data) - set(TOP_LEVEL_FIELDS))
    if unknown:
        raise TrialFormatError(unknown[0], "is not a field of a pinid trial",
                               ", ".join(TOP_LEVEL_FIELDS))
    columns = data.get("columns")
    if not isinstance(columns, dict):
        raise TrialFormatError("columns", "is missing", "an object of named columns")
    unmeasured = check_unmeasured(data.get("unmeasured", []))
    absent = {COORDINATE_COLUMNS[COORDINATES.index(name)] for name in unmeasured}
    present = tuple(name for name in REQUIRED_COLUMNS if name not in absent)
    for name in present:
        if name not in columns:
            raise TrialFormatError(f"columns.{name}", "is missing",
                                   "columns " + ", ".join(present))
    given = sorted(absent & set(columns))
    if given:
        raise TrialFormatError(f"columns.{given[0]}", "is given for an unmeasured coordinate",
                               "no column, or drop it from unmeasured")
    arrays = {name: _numbers(f"columns.{name}", columns[name]) for name in present}
    empty = [name for name, values in arrays.items() if len(values) == 0]
    if len(empty) == len(arrays):
        raise TrialFormatError("columns", f"are all empty ({', '.join(empty)})",
                               "at least 3 samples in each column")
    n = len(arrays["time_s"])
    if n < 3:
        raise TrialFormatError("columns.time_s", f"has {n} samples", "at least 3")
    for name, values in arrays.items():
        if len(values) != n:
            raise TrialFormatError(f"columns.{name}", f"has {len(values)} samples",
                                   f"{n}, as many as time_s")
    events = _events_from_dict(data.get("events"))
    meta = data.get("participant")
    if not isinstance(meta, dict):
        raise TrialFormatError("participant", "is missing", "height_m, mass_kg, name, sex")
    try:
        participant = Participant.from_dict(meta)
    except InputError as error:
        field = error.field if error.field == "participant" else f"participant.{error.field}"
        raise TrialFormatError(field, str(error).split(": ", 1)[1]) from None
    truth = _check_truth(data.get("truth"), n)
    name = check_name("name", data.get("name", source), TrialFormatError)
    q = np.column_stack([arrays[c] if c in arrays else np.full(n, UNMEASURED_FILL_RAD)
                         for c in COORDINATE_COLUMNS])
    trial = Trial(participant, arrays["time_s"], arrays["belt_speed_mps"], q, events,
                  truth=truth, name=name, unmeasured=unmeasured)
    check_trial_ranges(trial)
    return trial


def _events_from_dict(events_data: Any) -> dict[str, GaitEvents]:
    if not isinstance(events_data, dict):
        raise TrialFormatError("events", "is missing", "events for legs r and l")
    unknown = sorted(set(events_data) - set(SIDES))
    if unknown:
        raise TrialFormatError(f"events.{unknown[0]}", "is not a leg", "r and l")
    events = {}
    for side in SIDES:
        leg = events_data.get(side)
        if not isinstance(leg, dict) or set(leg) != set(EVENT_KINDS):
            raise TrialFormatError(f"events.{side}", "is missing, incomplete or has extra fields",
                                   "exactly heel_strike_s and toe_off_s lists")
        events[side] = GaitEvents(*(_numbers(f"events.{side}.{k}", leg[k], "a flat list of "
                                             "times (s)") for k in EVENT_KINDS))
    return events


def load_trial(path: str | os.PathLike) -> Trial:
    """Read and validate a trial file; raises :class:`TrialFormatError` on any defect."""
    try:
        data = read_json(path, "trial")
    except PathError as error:
        raise TrialFormatError("trial", str(error).split(": ", 1)[1]) from None
    return trial_from_dict(data, source=Path(path).name)


def save_trial(trial: Trial, path: str | os.PathLike) -> Path:
    """Write ``trial`` as JSON atomically (temporary file, then rename)."""
    path = check_output_file(path, "path")
    return write_text_atomic(path, json.dumps(trial.to_dict(), separators=(",", ":")))
