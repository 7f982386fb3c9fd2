"""Read a processed gait table (CSV, TSV, OpenSim ``.mot``/``.sto``) into a pinid Trial.

Labs hand on processed data as tables of joint angles, belt speeds and forces, each lab with
its own column names, units, signs and zeros. A *map* (TOML) says, for each of pinid's columns,
where it comes from::

    [participant]
    name = "P15"
    height_m = 1.832
    mass_kg = 79.4

    [time]
    column = "time"
    unit = "s"                         # s or ms

    [belt_speed]
    column = ["LeftBeltSpeed", "RightBeltSpeed"]   # several columns: their mean
    unit = "m/s"                       # m/s or mm/s

    [pelvis]                           # the hip joint centre, or the whole-body centre of mass
    x = "COM_x"                        # forward
    z = "COM_y"                        # up
    unit = "m"                         # m or mm
    point = "com"                      # "hip" or "com"

    [angles]                           # pinid value = sign * (value + offset), offset in `unit`
    r_hip = { column = "RightHipFlexionAngle", unit = "rad" }
    r_ankle = { column = "RightAnklePlantarFlexionAngle", unit = "rad", offset = 1.5707963 }
    trunk = "not measured"             # not tracked, not scored

    [events]                           # gait events: from the vertical GRF of each foot ...
    grf = { r = "RightGRF_y", l = "LeftGRF_y", unit = "N" }
    # ... or from an events file (``events`` argument), by its column names:
    file_columns = { r_heel_strike = "rhs", r_toe_off = "rto", l_heel_strike = "lhs",
                     l_toe_off = "lto" }

Each angle needs sign, unit and zero in pinid's convention (:mod:`pinid.conventions`: hip
flexion, knee flexion, ankle plantarflexion positive, all zero upright with the foot flat).
A pelvis given as the centre of mass (``point = "com"``) is moved to the hip joint centre by
the model's own centre-of-mass offset at each sample's angles (the Winter-scaled body of the
participant; an unmeasured trunk taken upright). The table may be sampled unevenly: the window
is resampled onto a uniform grid (``rate_hz``) by linear interpolation; a gap in the table
longer than ``max_gap_s`` inside the window is an error naming its time. Events come from the
GRF columns where each foot's vertical force crosses 0.05 body weights (as ``pinid import
moore``) unless an events file is given.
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
from ..conventions import COORDINATES, GRAVITY_MPS2, SIDES
from ..errors import InputError, PathError, TrialFormatError, check_number
from ..events import CONTACT_THRESHOLD_BW, MINIMUM_PHASE_S
from ..trial import UNMEASURABLE, UNMEASURED_FILL_RAD, GaitEvents, Trial, check_trial_ranges

NOT_MEASURED = "not measured"
ANGLE_NAMES: tuple[str, ...] = COORDINATES[2:]
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3},
    "speed": {"m/s": 1.0, "mm/s": 1e-3},
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "force": {"N": 1.0, "kN": 1e3, "BW": 1.0},  # BW: times the participant's weight
}
TABLE_SUFFIXES = (".csv", ".tsv", ".txt", ".mot", ".sto")
EVENT_FILE_KEYS = ("r_heel_strike", "r_toe_off", "l_heel_strike", "l_toe_off")


class TableMapError(InputError):
    """A map that cannot be applied to its table (missing column, bad unit)."""


@dataclass(frozen=True)
class Source:
    """Columns (their mean), unit factor to SI, sign and offset (in the column's unit)."""

    columns: tuple[str, ...]
    factor: float
    sign: float = 1.0
    offset: float = 0.0
    unit: str = ""

    def values(self, table: dict[str, np.ndarray], where: str) -> np.ndarray:
        for column in self.columns:
            if column not in table:
                raise TableMapError(where, f"names the column {column!r}, which the table "
                                    "lacks", "one of the table's columns")
        raw = np.mean([table[c] for c in self.columns], axis=0)
        return self.sign * (raw + self.offset) * self.factor


@dataclass(frozen=True)
class TableMap:
    """How a table's columns become a pinid trial (see the module docstring)."""

    participant: Participant
    time: Source
    belt_speed: Source
    pelvis_x: Source
    pelvis_z: Source
    pelvis_point: str
    angles: dict[str, Source | None]
    grf: dict[str, Source] = field(default_factory=dict)
    event_columns: dict[str, str] = field(default_factory=dict)

    @property
    def unmeasured(self) -> tuple[str, ...]:
        return tuple(name for name in ANGLE_NAMES if self.angles[name] is None)


def _source(where: str, entry: Any, kind: str, default_unit: str | None = None) -> Source:
    if isinstance(entry, str):
        entry = {"column": entry}
    if not isinstance(entry, dict) or "column" not in entry:
        raise TableMapError(where, f"is {entry!r}", "a column name or {column = ..., unit = ...}")
    unknown = sorted(set(entry) - {"column", "unit", "sign", "offset"})
    if unknown:
        raise TableMapError(f"{where}.{unknown[0]}", "is not a key of a column entry",
                            "column, unit, sign, offset")
    columns = entry["column"]
    columns = (columns,) if isinstance(columns, str) else tuple(columns)
    if not columns or not all(isinstance(c, str) and c for c in columns):
        raise TableMapError(f"{where}.column", f"is {entry['column']!r}",
                            "a column name or a list of them")
    unit = entry.get("unit", default_unit)
    if unit not in UNITS[kind]:
        raise TableMapError(f"{where}.unit", f"{unit!r} is not a {kind} unit",
                            " or ".join(UNITS[kind]))
    sign = entry.get("sign", 1)
    if sign not in (1, -1):
        raise TableMapError(f"{where}.sign", f"is {sign!r}", "1 or -1")
    offset = entry.get("offset", 0.0)
    if isinstance(offset, bool) or not isinstance(offset, int | float) or not math.isfinite(
            offset):
        raise TableMapError(f"{where}.offset", f"is {offset!r}", "a finite number")
    return Source(columns, UNITS[kind][unit], float(sign), float(offset), unit)


def _section(data: dict, name: str, required: bool = True) -> dict:
    section = data.get(name)
    if section is None and not required:
        return {}
    if not isinstance(section, dict):
        raise TableMapError(name, "is missing" if section is None else f"is {section!r}",
                            f"a [{name}] table")
    return section


def table_map_from_dict(data: dict[str, Any], participant: Participant | None = None) -> TableMap:
    """A :class:`TableMap` from a parsed map; ``participant`` overrides its ``[participant]``."""
    unknown = sorted(set(data) - {"participant", "time", "belt_speed", "pelvis", "angles",
                                  "events"})
    if unknown:
        raise TableMapError(unknown[0], "is not a section of a table map",
                            "participant, time, belt_speed, pelvis, angles, events")
    if participant is None:
        try:
            participant = Participant.from_dict({"name": "trial",
                                                 **_section(data, "participant")})
        except InputError as error:
            field_name = error.field if error.field == "participant" else \
                f"participant.{error.field}"
            raise TableMapError(field_name, str(error).split(": ", 1)[1]) from None
    time = _source("time", _section(data, "time"), "time", "s")
    belt = _source("belt_speed", _section(data, "belt_speed"), "speed", "m/s")
    pelvis = _section(data, "pelvis")
    point = pelvis.get("point", "hip")
    if point not in ("hip", "com"):
        raise TableMapError("pelvis.point", f"is {point!r}", "hip or com")
    for axis in ("x", "z"):
        if axis not in pelvis:
            raise TableMapError(f"pelvis.{axis}", "is missing", "a column name")
    unit = pelvis.get("unit", "m")
    pelvis_x = _source("pelvis.x", {"column": pelvis["x"], "unit": unit,
                                    "sign": pelvis.get("x_sign", 1)}, "length")
    pelvis_z = _source("pelvis.z", {"column": pelvis["z"], "unit": unit}, "length")
    angles_data = _section(data, "angles")
    unknown = sorted(set(angles_data) - set(ANGLE_NAMES))
    if unknown:
        raise TableMapError(f"angles.{unknown[0]}", "is not a pinid angle",
                            ", ".join(ANGLE_NAMES))
    angles: dict[str, Source | None] = {}
    for name in ANGLE_NAMES:
        entry = angles_data.get(name)
        if entry is None:
            raise TableMapError(f"angles.{name}", "is missing",
                                f'a column entry, or "{NOT_MEASURED}"')
        if entry == NOT_MEASURED:
            if name not in UNMEASURABLE:
                raise TableMapError(f"angles.{name}", "cannot be unmeasured",
                                    "a column entry (only " + ", ".join(UNMEASURABLE)
                                    + " may be unmeasured)")
            angles[name] = None
        else:
            angles[name] = _source(f"angles.{name}", entry, "angle", "rad")
    events = _section(data, "events", required=False)
    unknown = sorted(set(events) - {"grf", "file_columns"})
    if unknown:
        raise TableMapError(f"events.{unknown[0]}", "is not a key of [events]",
                            "grf, file_columns")
    grf = {}
    if "grf" in events:
        entry = events["grf"]
        if not isinstance(entry, dict) or set(entry) - {"r", "l", "unit"} or not {
                "r", "l"} <= set(entry):
            raise TableMapError("events.grf", f"is {entry!r}", "{r = ..., l = ..., unit = ...}")
        for side in SIDES:
            grf[side] = _source(f"events.grf.{side}", {"column": entry[side],
                                                       "unit": entry.get("unit", "N")}, "force")
    file_columns = events.get("file_columns", {})
    if file_columns and (not isinstance(file_columns, dict)
                         or set(file_columns) != set(EVENT_FILE_KEYS)):
        raise TableMapError("events.file_columns", f"is {file_columns!r}",
                            "exactly " + ", ".join(EVENT_FILE_KEYS))
    return TableMap(participant, time, belt, pelvis_x, pelvis_z, point, angles, grf,
                    dict(file_columns))


def load_table_map(path: str | os.PathLike, participant: Participant | None = None) -> TableMap:
    """Read a map file (TOML); errors name the file's field."""
    path = Path(path)
    if not path.is_file():
        raise PathError("map", f"{path} is not a file", "a TOML map file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise TableMapError("map", f"{path.name} is not valid TOML ({error})") from None
    return table_map_from_dict(data, participant)


def read_table(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The numeric columns of a CSV, TSV or OpenSim ``.mot``/``.sto`` file, by header name."""
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise PathError("table", f"{path} is not a file", "a CSV, TSV, .mot or .sto file")
    suffix = path.suffix.lower()
    if suffix not in TABLE_SUFFIXES:
        raise PathError("table", f"{path.name} has the suffix {suffix!r}",
                        " ".join(TABLE_SUFFIXES))
    skip = 0
    if suffix in (".mot", ".sto"):  # OpenSim: a header block ending at "endheader"
        with path.open(encoding="utf-8", errors="replace") as handle:
            lines = [line.strip().lower() for line in handle]
        if "endheader" not in lines:
            raise TrialFormatError("table", f"{path.name} has no 'endheader' line",
                                   "an OpenSim storage file")
        skip = lines.index("endheader") + 1
    separator = "," if suffix == ".csv" else r"\s+" if suffix in (".mot", ".sto") else None
    try:
        frame = pd.read_csv(path, sep=separator, skiprows=skip, engine="python")
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as error:
        raise TrialFormatError("table", f"{path.name} cannot be parsed ({error})") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    return {name: pd.to_numeric(frame[name], errors="coerce").to_numpy(float)
            for name in frame.columns}


def read_event_file(path: str | os.PathLike, columns: dict[str, str]) -> dict[str, GaitEvents]:
    """Gait events from a table of event times (s), one column per leg and kind; blank or NaN
    cells pad the shorter columns."""
    if not columns:
        raise TableMapError("events.file_columns", "is missing",
                            "the events file's column of each of " + ", ".join(EVENT_FILE_KEYS))
    table = read_table(path)
    times = {}
    for key in EVENT_FILE_KEYS:
        name = columns[key]
        if name not in table:
            raise TableMapError(f"events.file_columns.{key}", f"names the column {name!r}, "
                                f"which {Path(path).name} lacks", ", ".join(table))
        values = table[name]
        times[key] = np.sort(values[np.isfinite(values)])
    return {side: GaitEvents(times[f"{side}_heel_strike"], times[f"{side}_toe_off"])
            for side in SIDES}


def _grf_events(time_s: np.ndarray, vertical: dict[str, np.ndarray], weight_n: float
                ) -> dict[str, GaitEvents]:
    """Events where each leg's vertical force crosses the contact threshold (as pinid.events)."""
    from ..events import gait_events

    n = len(time_s)
    grf = np.zeros((8, n))
    grf[1], grf[5] = vertical["r"], vertical["l"]
    return gait_events(time_s, grf, weight_n, CONTACT_THRESHOLD_BW, MINIMUM_PHASE_S)


def _window_events(events: dict[str, GaitEvents], start_s: float, end_s: float
                   ) -> dict[str, GaitEvents]:
    """Events inside [start_s, end_s], shifted to the window's time."""
    def inside(values):
        values = np.asarray(values, float)
        return values[(values >= start_s) & (values <= end_s)] - start_s

    return {side: GaitEvents(inside(e.heel_strike_s), inside(e.toe_off_s))
            for side, e in events.items()}


def hip_from_com(participant: Participant, angles: np.ndarray, com_x: np.ndarray,
                 com_z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hip joint centre (x, z; m) from the whole-body centre of mass, by the Winter-scaled
    body's own centre-of-mass offset at each sample's angles (n × 7, rad)."""
    import pinocchio as pin

    from ..urdf import urdf_string

    model = pin.buildModelFromXML(urdf_string(participant))
    data = model.createData()
    x, z = np.empty(len(com_x)), np.empty(len(com_x))
    for k, row in enumerate(angles):
        q = np.concatenate([[0.0, 0.0], row])
        com = pin.centerOfMass(model, data, q)
        x[k], z[k] = com_x[k] - com[0], com_z[k] - com[2]
    return x, z


@dataclass(frozen=True)
class ImportedTable:
    """A trial read from a table and what the reading did."""

    trial: Trial
    source: str
    source_rate_hz: float
    window_s: tuple[float, float]
    strides: dict[str, int]

    def summary(self) -> str:
        unmeasured = ", ".join(self.trial.unmeasured) or "none"
        return (f"{self.source}: {self.source_rate_hz:.1f} Hz, window {self.window_s[0]:g}–"
                f"{self.window_s[1]:g} s resampled at {self.trial.sample_rate_hz:.0f} Hz "
                f"({len(self.trial.time_s)} samples); strides r {self.strides['r']}, "
                f"l {self.strides['l']}; mean belt speed "
                f"{float(np.mean(self.trial.belt_speed_mps)):.3f} m/s; not measured: "
                f"{unmeasured}")


def read_table_trial(path: str | os.PathLike, table_map: TableMap,
                     events_path: str | os.PathLike | None = None, start_s: float | None = None,
                     duration_s: float | None = None, rate_hz: float = 50.0,
                     max_gap_s: float = 0.1, name: str | None = None) -> ImportedTable:
    """A pinid :class:`~pinid.trial.Trial` from a processed gait table (module docstring).

    ``start_s`` (default: the table's first time) and ``duration_s`` (default: to its end)
    pick the window, in the table's own time (s).
    """
    check_number("rate_hz", rate_hz, 20.0, 200.0, "Hz")
    check_number("max_gap_s", max_gap_s, 0.0, 10.0, "s")
    table = read_table(path)
    time = table_map.time.values(table, "time.column")
    finite = np.isfinite(time)
    if finite.sum() < 3 or np.any(np.diff(time[finite]) <= 0):
        raise TrialFormatError("time", "is not strictly increasing", "increasing times")
    time = time[finite]
    table = {k: v[finite] for k, v in table.items()}
    first, last = float(time[0]), float(time[-1])
    start = first if start_s is None else check_number("start_s", start_s, first, last, "s")
    end = last if duration_s is None else start + check_number(
        "duration_s", duration_s, 1.0, last - start, "s")
    end = min(end, last)
    step = 1.0 / rate_hz
    grid = start + step * np.arange(int(math.floor((end - start) / step + 1e-9)) + 1)
    inside = (time >= start - max_gap_s) & (time <= grid[-1] + max_gap_s)
    gaps = np.diff(time[inside])
    if gaps.size and gaps.max() > max_gap_s:
        k = int(np.argmax(gaps))
        raise TrialFormatError("time", f"has a gap of {gaps[k]:.3f} s at "
                               f"{time[inside][k]:.3f} s", f"gaps of at most {max_gap_s:g} s "
                               "(max_gap_s)")

    def sampled(source: Source, where: str) -> np.ndarray:
        values = source.values(table, where)
        good = np.isfinite(values)
        if not np.all(good[inside]):
            k = int(np.argmax(~good & inside))
            raise TrialFormatError(where, f"has a missing value at {time[k]:.3f} s",
                                   "numbers throughout the window")
        return np.interp(grid, time[good], values[good])

    angles = np.column_stack([
        sampled(source, f"angles.{n}.column") if source is not None
        else np.full(len(grid), UNMEASURED_FILL_RAD)
        for n, source in table_map.angles.items()])
    belt = sampled(table_map.belt_speed, "belt_speed.column")
    pelvis_x = sampled(table_map.pelvis_x, "pelvis.x")
    pelvis_z = sampled(table_map.pelvis_z, "pelvis.z")
    participant = table_map.participant
    if table_map.pelvis_point == "com":
        pelvis_x, pelvis_z = hip_from_com(participant, angles, pelvis_x, pelvis_z)
    if events_path is not None:
        events = read_event_file(events_path, table_map.event_columns)
    elif table_map.grf:
        weight = participant.mass_kg * GRAVITY_MPS2
        vertical = {}
        for side, source in table_map.grf.items():
            factor = weight if source.unit == "BW" else 1.0
            vertical[side] = source.values(table, f"events.grf.{side}") * factor
            if not np.all(np.isfinite(vertical[side][inside])):
                raise TrialFormatError(f"events.grf.{side}", "has missing values in the window",
                                       "numbers throughout the window")
        window = inside & np.isfinite(vertical["r"]) & np.isfinite(vertical["l"])
        events = _grf_events(time[window], {s: v[window] for s, v in vertical.items()}, weight)
    else:
        raise TableMapError("events", "has neither GRF columns nor an events file",
                            "[events] grf = {...}, or an events file")
    events = _window_events(events, float(grid[0]), float(grid[-1]))
    q = np.column_stack([pelvis_x, pelvis_z, angles])
    trial_name = name or Path(path).stem
    trial = Trial(participant, grid - grid[0], belt, q, events,
                  name=_safe_name(trial_name), unmeasured=table_map.unmeasured)
    check_trial_ranges(trial)
    strides = {side: int(len(e.heel_strike_s)) for side, e in events.items()}
    rate = (len(time) - 1) / (last - first)
    return ImportedTable(trial, Path(path).name, rate, (float(grid[0]), float(grid[-1])), strides)


def _safe_name(name: str) -> str:
    cleaned = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
    return cleaned.strip("._") or "trial"
