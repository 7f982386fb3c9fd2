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
      "truth": {...}            # synthetic trials only: gains, noise, seed, clean motion
    }

Angles follow :mod:`pinid.conventions` (hip flexion, knee flexion, ankle plantarflexion
positive). ``pelvis_x_m`` is in the treadmill frame (the belt surface moves at −belt speed).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .anthropometry import Participant
from .conventions import COORDINATES, SIDES
from .errors import InputError, TrialFormatError
from .io.atomic import write_text_atomic

FORMAT_NAME = "pinid-trial"
FORMAT_VERSION = 1
COORDINATE_COLUMNS: tuple[str, ...] = tuple(
    f"{name}_m" if name.startswith("pelvis") else f"{name}_rad" for name in COORDINATES
)
REQUIRED_COLUMNS: tuple[str, ...] = ("time_s", "belt_speed_mps", *COORDINATE_COLUMNS)
EVENT_KINDS: tuple[str, ...] = ("heel_strike_s", "toe_off_s")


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

    def __post_init__(self) -> None:
        validate_trial_arrays(self.time_s, self.belt_speed_mps, self.q, self.events)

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
        columns |= {c: self.q[:, i] for i, c in enumerate(COORDINATE_COLUMNS)}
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
        }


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
    """Raise :class:`TrialFormatError` on NaN, bad shapes, non-increasing time, bad events."""
    time_s = np.asarray(time_s, float)
    if time_s.ndim != 1 or len(time_s) < 3:
        raise TrialFormatError("time_s", f"has {time_s.size} samples", "at least 3 samples")
    n = len(time_s)
    for name, values, shape in (("belt_speed_mps", belt_speed_mps, (n,)), ("q", q, (n, 9))):
        values = np.asarray(values, float)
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
    for side in SIDES:
        if side not in events:
            raise TrialFormatError(f"events.{side}", "is missing", "events for legs r and l")
        for kind in EVENT_KINDS:
            times = np.asarray(getattr(events[side], kind), float)
            label = f"events.{side}.{kind}"
            _check_finite(label, times)
            outside = (times < time_s[0]) | (times > time_s[-1])
            if np.any(outside):
                raise TrialFormatError(label, f"{times[outside][0]:g} s is outside the trial",
                                       f"{time_s[0]:g} to {time_s[-1]:g} s")
            if np.any(np.diff(times) <= 0):
                raise TrialFormatError(label, "is not strictly increasing", "sorted times")


def _check_finite(name: str, values: np.ndarray) -> None:
    bad = ~np.isfinite(values)
    if np.any(bad):
        raise TrialFormatError(name, f"has a non-finite value at sample {int(np.argmax(bad))}",
                               "finite numbers")


def trial_from_dict(data: Any, source: str = "trial") -> Trial:
    """Build a :class:`Trial` from the parsed JSON, with typed errors for every defect."""
    if not isinstance(data, dict) or data.get("format") != FORMAT_NAME:
        raise TrialFormatError("format", f"{source} is not a pinid trial", f'"{FORMAT_NAME}"')
    if data.get("version") != FORMAT_VERSION:
        raise TrialFormatError("version", f"{data.get('version')!r} is unsupported",
                               str(FORMAT_VERSION))
    columns = data.get("columns")
    if not isinstance(columns, dict):
        raise TrialFormatError("columns", "is missing", "an object of named columns")
    for name in REQUIRED_COLUMNS:
        if name not in columns:
            raise TrialFormatError(f"columns.{name}", "is missing",
                                   "columns " + ", ".join(REQUIRED_COLUMNS))
    arrays = {}
    for name in REQUIRED_COLUMNS:
        try:
            arrays[name] = np.array([math.nan if v is None else v for v in columns[name]], float)
        except (TypeError, ValueError):
            raise TrialFormatError(f"columns.{name}", "holds non-numbers", "numbers") from None
        if arrays[name].ndim != 1:
            raise TrialFormatError(f"columns.{name}", "is not a flat list", "a list of numbers")
    lengths = {len(v) for v in arrays.values()}
    if len(lengths) != 1:
        raise TrialFormatError("columns", f"have different lengths {sorted(lengths)}",
                               "equal lengths")
    events_data = data.get("events")
    if not isinstance(events_data, dict):
        raise TrialFormatError("events", "is missing", "events for legs r and l")
    events = {}
    for side in SIDES:
        leg = events_data.get(side)
        if not isinstance(leg, dict) or any(k not in leg for k in EVENT_KINDS):
            raise TrialFormatError(f"events.{side}", "is missing or incomplete",
                                   "heel_strike_s and toe_off_s lists")
        try:
            events[side] = GaitEvents(*(np.array(leg[k], float) for k in EVENT_KINDS))
        except (TypeError, ValueError):
            raise TrialFormatError(f"events.{side}", "holds non-numbers", "numbers") from None
    meta = data.get("participant")
    if not isinstance(meta, dict):
        raise TrialFormatError("participant", "is missing", "height_m, mass_kg, name, sex")
    participant = Participant.from_dict(meta)
    q = np.column_stack([arrays[c] for c in COORDINATE_COLUMNS])
    return Trial(participant, arrays["time_s"], arrays["belt_speed_mps"], q, events,
                 truth=data.get("truth") or {}, name=str(data.get("name", source)))


def load_trial(path: str | os.PathLike) -> Trial:
    """Read and validate a trial file; raises :class:`TrialFormatError` on any defect."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TrialFormatError("path", f"{path} does not exist", "an existing file") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise TrialFormatError("path", f"{path} is not JSON ({error})", "a pinid trial file") \
            from None
    return trial_from_dict(data, source=path.name)


def save_trial(trial: Trial, path: str | os.PathLike) -> Path:
    """Write ``trial`` as JSON atomically (temporary file, then rename)."""
    return write_text_atomic(path, json.dumps(trial.to_dict(), separators=(",", ":")))
