"""The three files of a Moore, Hnat & van den Bogert (2015) trial folder: format and parsing.

A trial folder (``T020/``) holds, as written by Motek's D-Flow and the data set's scripts
(csu-hmc/GaitAnalysisToolKit reads the same files):

- ``mocap-020.txt``: tab-separated, one header line, values ``%1.6f``, about 100 Hz.
  ``TimeStamp`` (s, D-Flow clock; it drifts, so time is ``FrameNumber`` / 100),
  ``FrameNumber``, then ``<MARKER>.PosX/.PosY/.PosZ`` (m) of the marker set, then the force
  plates ``FP1.*`` (left belt) and ``FP2.*`` (right belt): ``.CopX/Y/Z`` (m), ``.ForX/Y/Z`` (N),
  ``.MomX/Y/Z`` (N m), then ``Channel<n>.Anlg`` (V). Lab axes: X right, Y up, Z backward.
  A marker the cameras lost is written as its last value by D-Flow ≤ 3.16.1 and as
  ``0.000000`` on all three axes by later versions.
- ``record-020.txt``: tab-separated ``Time`` (D-Flow clock, as ``TimeStamp``),
  ``LeftBeltSpeed``, ``RightBeltSpeed`` (m/s) at a variable rate. Events are comment blocks
  ``#`` / ``# EVENT D - COUNT 1`` / ``#``; an event starts at the data row before its block and
  lasts until the next event.
- ``meta-020.yml``: ``subject`` (id, age, mass, mass-units, height, height-units, gender) and
  ``trial`` (id, nominal-speed, dflow-version, marker-set ``full`` or ``lower``, and
  ``events``: letter → name, e.g. ``D: Longitudinal Perturbation``).

Every defect raises :class:`MooreFileError`, one line naming the file and the field.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..anthropometry import Participant
from ..errors import ParticipantError, TrialFormatError

MOCAP_FRAME_RATE_HZ = 100.0
"""``FrameNumber`` counts frames of the 100-Hz motion capture."""
FORCE_PLATES: dict[str, str] = {"l": "FP1", "r": "FP2"}
"""Force plate of each leg: FP1 under the left belt, FP2 under the right."""
FORCE_PLATE_FIELDS: tuple[str, ...] = ("CopX", "CopY", "CopZ", "ForX", "ForY", "ForZ",
                                       "MomX", "MomY", "MomZ")
AXES: tuple[str, ...] = ("PosX", "PosY", "PosZ")
LAST_REPEATING_DFLOW: tuple[int, ...] = (3, 16, 1)
"""The last D-Flow version that repeats a lost marker's last value (later ones write zeros)."""
MASS_UNITS, HEIGHT_UNITS = "kg", "m"
MARKER_SETS: tuple[str, ...] = ("full", "lower")
STANDARD_EVENTS: dict[str, str] = {
    "A": "Force Plate Zeroing", "B": "Calibration Pose", "C": "First Normal Walking",
    "D": "Longitudinal Perturbation", "E": "Second Normal Walking", "F": "Unloaded End",
}
"""The events of the data set's perturbation trials (letter → name)."""
_EVENT_LINE = re.compile(r"^#\s*EVENT\s+(\S+)\s*-\s*COUNT\s+(\d+)\s*$")


class MooreFileError(TrialFormatError):
    """A Moore trial file is missing, truncated, lacks a column, or holds a bad value."""

    def __init__(self, path: str | Path, field: str, problem: str, expected: str | None = None):
        self.path = Path(path)
        super().__init__(f"{self.path.name}: {field}", problem, expected)


@dataclass(frozen=True)
class MooreMeta:
    """What ``meta-NNN.yml`` says about the participant and the trial."""

    path: Path
    participant: Participant
    subject_id: str
    trial_id: str
    nominal_speed_mps: float | None
    dflow_version: tuple[int, ...] | None
    marker_set: str
    events: dict[str, str]

    @property
    def repeats_lost_markers(self) -> bool | None:
        """True: lost markers repeat their last value; False: zeros; None: version unknown."""
        if self.dflow_version is None:
            return None
        return self.dflow_version <= LAST_REPEATING_DFLOW


@dataclass(frozen=True)
class RecordEvent:
    """One event block: its letter, count and start (s, D-Flow clock)."""

    letter: str
    count: int
    time_s: float


@dataclass(frozen=True)
class Record:
    """``record-NNN.txt``: D-Flow time (s), belt speeds (m/s), events in file order."""

    path: Path
    time_s: np.ndarray
    left_belt_mps: np.ndarray
    right_belt_mps: np.ndarray
    events: tuple[RecordEvent, ...]


@dataclass(frozen=True)
class Mocap:
    """``mocap-NNN.txt``: the header and the parsed columns (name → values)."""

    path: Path
    header: tuple[str, ...]
    columns: dict[str, np.ndarray]


def find_trial_files(folder: str | Path) -> tuple[Path, Path, Path]:
    """(mocap, record, meta) paths of a trial folder; error if one is missing or ambiguous."""
    folder = Path(folder)
    if not folder.is_dir():
        raise MooreFileError(folder, "folder", "does not exist", "a trial folder such as T020/")
    found = []
    for stem, suffix in (("mocap", "txt"), ("record", "txt"), ("meta", "yml")):
        matches = sorted(folder.glob(f"{stem}-*.{suffix}"))
        if len(matches) != 1:
            raise MooreFileError(folder, f"{stem}-NNN.{suffix}",
                                 f"{len(matches)} files found in {folder}", "exactly one")
        found.append(matches[0])
    return found[0], found[1], found[2]


def parse_dflow_version(text: str) -> tuple[int, ...]:
    """(3, 16, 2) of "3.16.2" or "3.16.2rc4"; () if the text starts with no number."""
    match = re.match(r"\s*(\d+(?:\.\d+)*)", text)
    return tuple(int(n) for n in match.group(1).split(".")) if match else ()


def _meta_number(path: Path, section: dict, key: str, field: str) -> float:
    value = section.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or value != value:
        raise MooreFileError(path, field, f"{value!r} is not a number", "a number")
    return float(value)


def _meta_unit(path: Path, section: dict, key: str, expected: str) -> None:
    unit = section.get(key, expected)
    if str(unit).strip() != expected:
        raise MooreFileError(path, f"subject.{key}", f"{unit!r} is not supported", expected)


def read_meta(path: str | Path) -> MooreMeta:
    """Parse and check ``meta-NNN.yml``."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise MooreFileError(path, "file", f"cannot be read ({error.strerror})") from None
    except yaml.YAMLError as error:
        raise MooreFileError(path, "file", f"is not YAML ({str(error).splitlines()[0]})") \
            from None
    for section in ("subject", "trial"):
        if not isinstance((data or {}).get(section), dict):
            raise MooreFileError(path, section, "is missing", "a mapping")
    subject, trial = data["subject"], data["trial"]
    _meta_unit(path, subject, "mass-units", MASS_UNITS)
    _meta_unit(path, subject, "height-units", HEIGHT_UNITS)
    mass = _meta_number(path, subject, "mass", "subject.mass")
    height = _meta_number(path, subject, "height", "subject.height")
    gender = str(subject.get("gender", "")).strip().lower()
    sex = gender if gender in ("female", "male") else "unspecified"
    subject_id = str(subject.get("id", path.stem.removeprefix("meta-")))
    try:
        participant = Participant(height_m=height, mass_kg=mass, name=subject_id, sex=sex)
    except ParticipantError as error:
        field = "subject.height" if error.field == "height_m" else "subject.mass"
        raise MooreFileError(path, field, str(error).split(": ", 1)[1]) from None
    marker_set = str(trial.get("marker-set", "full")).strip().lower()
    if marker_set not in MARKER_SETS:
        raise MooreFileError(path, "trial.marker-set", f"{marker_set!r} is unknown",
                             " or ".join(MARKER_SETS))
    events = trial.get("events") or {}
    if not isinstance(events, dict):
        raise MooreFileError(path, "trial.events", "is not a mapping", "letter: name pairs")
    version = trial.get("dflow-version")
    numbers = parse_dflow_version(str(version)) if version is not None else ()
    speed = trial.get("nominal-speed")
    return MooreMeta(path, participant, subject_id, str(trial.get("id", "")),
                     float(speed) if isinstance(speed, int | float) else None,
                     numbers or None, marker_set,
                     {str(k).strip(): str(v).strip() for k, v in events.items()})


def _read_lines(path: Path) -> list[str]:
    try:
        return path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as error:
        raise MooreFileError(path, "file", f"cannot be read ({error.strerror})") from None


def _split_header(path: Path, line: str) -> tuple[str, ...]:
    names = [n.strip() for n in line.split("\t")]
    while names and not names[-1]:
        names.pop()  # a trailing tab
    if len(names) < 2:
        raise MooreFileError(path, "header", "has fewer than two tab-separated columns",
                             "a tab-separated header line")
    return tuple(names)


def _check_increasing(path, name: str, values: np.ndarray, lines, what: str) -> None:
    """A one-line error naming the first line where column ``name`` does not increase."""
    steps = np.diff(values) <= 0
    if np.any(steps):
        line = lines[int(np.argmax(steps)) + 1]
        raise MooreFileError(path, name, f"does not increase at line {line}", f"increasing {what}")


def _numbers(path: Path, rows: list[list[str]], names: list[str], lines: list[int]
             ) -> dict[str, np.ndarray]:
    """The columns ``names`` of string ``rows`` as floats; error naming line and column."""
    try:
        values = np.array(rows, dtype=str).astype(float) if rows else np.zeros((0, len(names)))
    except ValueError:
        for row, line in zip(rows, lines, strict=True):
            for text, name in zip(row, names, strict=True):
                try:
                    float(text)
                except ValueError:
                    raise MooreFileError(path, name, f"{text!r} at line {line} is not a "
                                         "number", "numbers") from None
        raise
    bad = ~np.isfinite(values)
    if bad.any():
        row, column = np.argwhere(bad)[0]
        raise MooreFileError(path, names[column], f"{rows[row][column]} at line {lines[row]}",
                             "finite numbers")
    return {name: values[:, i] for i, name in enumerate(names)}


def _table_rows(path: Path, header: tuple[str, ...], data: list[tuple[int, str]],
                wanted: list[str]) -> tuple[list[list[str]], list[int]]:
    """The fields ``wanted`` of each data line; error on a truncated (short) line."""
    index = [header.index(name) for name in wanted]
    rows, lines = [], []
    for number, line in data:
        fields = line.split("\t")
        if len(fields) < len(header):
            raise MooreFileError(path, f"line {number}", f"has {len(fields)} of "
                                 f"{len(header)} fields (truncated row)", "complete rows")
        rows.append([fields[i] for i in index])
        lines.append(number)
    return rows, lines


def read_mocap(path: str | Path, markers: tuple[str, ...]) -> Mocap:
    """Parse ``mocap-NNN.txt``: time, frame number, ``markers``' positions, plate forces.

    Only these columns are converted (a full file has ~200); every row is checked for length.
    """
    path = Path(path)
    text = _read_lines(path)
    if not text:
        raise MooreFileError(path, "header", "is missing (empty file)", "a header line")
    header = _split_header(path, text[0])
    if not any(n.startswith(tuple(f"{p}." for p in FORCE_PLATES.values())) for n in header):
        raise MooreFileError(path, "FP1.ForY", "no force-plate columns (FP1.*, FP2.*)",
                             "the treadmill's force plates")
    wanted = ["TimeStamp", "FrameNumber", *(f"{m}.{a}" for m in markers for a in AXES),
              *(f"{plate}.ForY" for plate in FORCE_PLATES.values())]
    for name in wanted:
        if name not in header:
            raise MooreFileError(path, name, "is missing", "a column of that name")
    data = [(k + 1, line) for k, line in enumerate(text) if k > 0 and line.strip()]
    rows, lines = _table_rows(path, header, data, wanted)
    if len(rows) < 3:
        raise MooreFileError(path, "rows", f"{len(rows)} data rows", "at least 3")
    columns = _numbers(path, rows, wanted, lines)
    _check_increasing(path, "FrameNumber", columns["FrameNumber"], lines, "frame numbers")
    if np.any(np.diff(columns["TimeStamp"]) <= 0):
        k = int(np.argmax(np.diff(columns["TimeStamp"]) <= 0))
        raise MooreFileError(path, "TimeStamp", f"does not increase at line {lines[k + 1]}",
                             "increasing times")
    return Mocap(path, header, columns)


def read_record(path: str | Path) -> Record:
    """Parse ``record-NNN.txt``: time, belt speeds and the event blocks."""
    path = Path(path)
    text = _read_lines(path)
    header, data, events, last_time_line = None, [], [], None
    pending: list[tuple[str, int]] = []  # blocks seen before any data row
    for number, line in enumerate(text, start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            match = _EVENT_LINE.match(stripped)
            if match:
                block = (match.group(1), int(match.group(2)))
                (pending if last_time_line is None else events).append(
                    (*block, last_time_line))
            continue
        if header is None:
            header = _split_header(path, line)
            continue
        data.append((number, line))
        last_time_line = len(data) - 1
    if header is None:
        raise MooreFileError(path, "header", "is missing", "Time, LeftBeltSpeed, RightBeltSpeed")
    wanted = ["Time", "LeftBeltSpeed", "RightBeltSpeed"]
    for name in wanted:
        if name not in header:
            raise MooreFileError(path, name, "is missing", "a column of that name")
    rows, lines = _table_rows(path, header, data, wanted)
    if len(rows) < 2:
        raise MooreFileError(path, "rows", f"{len(rows)} data rows", "at least 2")
    columns = _numbers(path, rows, wanted, lines)
    time_s = columns["Time"]
    _check_increasing(path, "Time", time_s, lines, "times")
    blocks = [RecordEvent(letter, count, float(time_s[0])) for letter, count, _ in pending]
    blocks += [RecordEvent(letter, count, float(time_s[row])) for letter, count, row in events]
    return Record(path, time_s, columns["LeftBeltSpeed"], columns["RightBeltSpeed"],
                  tuple(blocks))


# --- marker sets -------------------------------------------------------------------------------
def _sided(*stems: str) -> tuple[str, ...]:
    return tuple(f"{side}{stem}" for stem in stems for side in ("L", "R"))


HEAD_MARKERS = _sided("FHD", "BHD")
TRUNK_MARKERS = ("C7", "T10", "CLAV", "STRN", "SACR", *_sided("ASI"))
ARM_MARKERS = _sided("UPA", "ELB", "FRM", "WRA", "WRB", "FIN")
SHOULDER_MARKERS = _sided("SHO")
LEG_MARKERS = _sided("GTRO", "THI", "LEK", "MEK", "TIB", "LM", "MM", "HEE", "MT5", "MT1", "TOE")
FULL_MARKER_SET: tuple[str, ...] = (*HEAD_MARKERS, *TRUNK_MARKERS, *SHOULDER_MARKERS,
                                    *ARM_MARKERS, *LEG_MARKERS)
"""The 47 markers pinid writes for ``marker-set: full`` (head, trunk, arms, legs)."""
LOWER_MARKER_SET: tuple[str, ...] = (*TRUNK_MARKERS, *SHOULDER_MARKERS, *LEG_MARKERS)
"""The 31 markers pinid writes for ``marker-set: lower`` (no head or arm markers)."""
