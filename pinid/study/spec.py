"""The study file: a TOML description of an identification study a person can read and edit.

Layout (every section but ``participants``/``trials`` has defaults; units in the key names)::

    [study]            name, seed (seeds every start's random initial guess), starts (per trial
                       and period)
    [solver]           backend ("ipopt", "sqp-osqp"), options (passed to the backend, e.g.
                       max_iter, tol)
    [identification]   swing_path ("auto", "stored", "fit"), gain_bounds ({P1 = [lo, hi], …}),
                       and pinid's identification settings (torque_knot_interval,
                       contact_constraints, contact_margin_bw, torque_rate_weight, homotopy, …)
    [synthesis]        duration_s (length of each synthetic trial), noise_deg, belt_std_mps,
                       periodic_gait ("continuation" or "direct"), ipopt_expand (IPOPT on one
                       expanded SX graph, default, as ``pinid synth``; false: the MX graph)
    periods = [{start_s, end_s}, …]   windows of each trial that are identified; the first is
                       the main data (Tables 2–5, Figs 2–4), the others the S5 cross-check
    [participants.NAME] sex, height_m, mass_kg, optional segment_lengths_m
    [[trials]]         participant, speed_mps, seed and true gains (synthetic), or file (a pinid
                       trial file, path relative to the study file) for measured data

Parsing raises :class:`~pinid.errors.InputError` naming the offending key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pinid.errors import InputError
from pinid.gains import GAIN_NAMES, Gains, check_true_gains

SEXES: tuple[str, ...] = ("female", "male", "unspecified")
PERIODIC_METHODS: tuple[str, ...] = ("continuation", "direct")
SWING_PATHS: tuple[str, ...] = ("auto", "stored", "fit")
IDENTIFICATION_KEYS: dict[str, type | tuple[type, ...]] = {
    "torque_knot_interval": int, "torque_knots_at_phase_changes": bool,
    "contact_constraints": bool, "contact_margin_bw": float,
    "contact_threshold_bw": float, "torque_rate_weight": float, "torque_weight": float,
    "fixed_gain_stage": bool, "homotopy": bool, "stage0_cutoff_hz": float,
    "stage0_tracks_raw": bool, "state_perturbation_deg": float,
}
"""Identification settings a study file may set (fields of pinid's ``Formulation`` and
``StartStrategy``)."""


@dataclass(frozen=True)
class ParticipantSpec:
    """A participant: sex, height (m), mass (kg), measured segment lengths (m)."""

    name: str
    sex: str
    height_m: float
    mass_kg: float
    segment_lengths_m: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {"sex": self.sex, "height_m": self.height_m,
                                "mass_kg": self.mass_kg}
        if self.segment_lengths_m:
            data["segment_lengths_m"] = dict(self.segment_lengths_m)
        return data


@dataclass(frozen=True)
class TrialSpec:
    """One trial: synthetic (participant, mean belt speed, seed, true gains) or a file."""

    participant: str
    speed_mps: float
    seed: int | None = None
    gains: dict[str, float] | None = None
    file: Path | None = None

    @property
    def trial_id(self) -> str:
        """``F1_1.2``: participant and speed, the cell of the paper's tables."""
        return f"{self.participant}_{self.speed_mps:.1f}"

    @property
    def synthetic(self) -> bool:
        return self.file is None

    def to_dict(self, relative_to: Path | None = None) -> dict[str, Any]:
        data: dict[str, Any] = {"participant": self.participant, "speed_mps": self.speed_mps}
        if self.file is not None:
            file = self.file
            if relative_to is not None and file.is_relative_to(relative_to):
                file = file.relative_to(relative_to)
            data["file"] = str(file)
        else:
            data |= {"seed": self.seed, "gains": dict(self.gains or {})}
        return data


@dataclass(frozen=True)
class Period:
    """A window of a trial (s, from the trial's first sample) that is identified."""

    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class Study:
    """A whole study (see the module docstring for the file layout)."""

    name: str
    participants: dict[str, ParticipantSpec]
    trials: tuple[TrialSpec, ...]
    seed: int = 1
    starts: int = 10
    backend: str = "ipopt"
    backend_options: dict[str, Any] = field(default_factory=dict)
    swing_path: str = "auto"
    gain_bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    identification: dict[str, Any] = field(default_factory=dict)
    duration_s: float = 10.0
    noise_deg: float = 0.5
    belt_std_mps: float = 0.1
    periodic_gait: str = "continuation"
    ipopt_expand: bool = True
    periods: tuple[Period, ...] = (Period(0.0, 10.0),)

    @property
    def start_count(self) -> int:
        """Number of identification starts in the study (trials × periods × starts)."""
        return len(self.trials) * len(self.periods) * self.starts

    def to_dict(self, relative_to: Path | None = None) -> dict[str, Any]:
        """The study as the nested dict the TOML file holds."""
        return {
            "study": {"name": self.name, "seed": self.seed, "starts": self.starts},
            "solver": {"backend": self.backend, "options": dict(self.backend_options)},
            "identification": {"swing_path": self.swing_path,
                               "gain_bounds": {k: list(v) for k, v in self.gain_bounds.items()},
                               **self.identification},
            "synthesis": {"duration_s": self.duration_s, "noise_deg": self.noise_deg,
                          "belt_std_mps": self.belt_std_mps,
                          "periodic_gait": self.periodic_gait,
                          "ipopt_expand": self.ipopt_expand},
            "periods": [{"start_s": p.start_s, "end_s": p.end_s} for p in self.periods],
            "participants": {n: p.to_dict() for n, p in self.participants.items()},
            "trials": [t.to_dict(relative_to) for t in self.trials],
        }


def _table(data: dict, key: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise InputError(key, f"is a {type(value).__name__}", "a table")
    return value


def _known(table: dict, name: str, keys) -> None:
    unknown = sorted(set(table) - set(keys))
    if unknown:
        raise InputError(f"{name}.{unknown[0]}", "is not a known key", ", ".join(sorted(keys)))


def _number(field_name: str, value: Any, low: float, high: float, unit: str = "") -> float:
    expected = f"{low:g} to {high:g}{' ' + unit if unit else ''}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(field_name, f"{value!r} is not a number", expected)
    if not math.isfinite(value) or not low <= value <= high:
        raise InputError(field_name, f"{value!r} is out of range", expected)
    return float(value)


def _integer(field_name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise InputError(field_name, f"{value!r} is not an integer in range",
                         f"an integer {low} to {high}")
    return value


def _choice(field_name: str, value: Any, choices) -> str:
    if value not in choices:
        raise InputError(field_name, f"{value!r} is unknown", ", ".join(choices))
    return value


def _participants(data: dict) -> dict[str, ParticipantSpec]:
    participants = {}
    for name, entry in _table(data, "participants").items():
        where = f"participants.{name}"
        if not isinstance(entry, dict):
            raise InputError(where, "is not a table", "sex, height_m, mass_kg")
        _known(entry, where, ("sex", "height_m", "mass_kg", "segment_lengths_m"))
        lengths = entry.get("segment_lengths_m", {})
        if not isinstance(lengths, dict):
            raise InputError(f"{where}.segment_lengths_m", "is not a table", "segment = m")
        participants[name] = ParticipantSpec(
            name, _choice(f"{where}.sex", entry.get("sex", "unspecified"), SEXES),
            _number(f"{where}.height_m", entry.get("height_m"), 0.5, 2.5, "m"),
            _number(f"{where}.mass_kg", entry.get("mass_kg"), 20.0, 300.0, "kg"),
            {k: _number(f"{where}.segment_lengths_m.{k}", v, 0.01, 2.0, "m")
             for k, v in lengths.items()})
    return participants


def _gains(where: str, gains: Any) -> dict[str, float]:
    if not isinstance(gains, dict):
        raise InputError(where, "is missing or not a table", ", ".join(GAIN_NAMES))
    _known(gains, where, GAIN_NAMES)
    missing = [n for n in GAIN_NAMES if n not in gains]
    if missing:
        raise InputError(f"{where}.{missing[0]}", "is missing", "all of " + ", ".join(GAIN_NAMES))
    values = {n: _number(f"{where}.{n}", gains[n], -1e6, 1e6) for n in GAIN_NAMES}
    try:  # what a synthesis accepts, refused here rather than in a worker later
        check_true_gains(Gains(**values))
    except InputError as error:
        name = error.field.rpartition(".")[2]
        raise InputError(f"{where}.{name}", str(error).split(": ", 1)[1]) from None
    return values


def _trial(index: int, entry: Any, participants: dict, folder: Path) -> TrialSpec:
    where = f"trials[{index}]"
    if not isinstance(entry, dict):
        raise InputError(where, "is not a table", "participant, speed_mps, seed, gains")
    _known(entry, where, ("participant", "speed_mps", "seed", "gains", "file"))
    speed = _number(f"{where}.speed_mps", entry.get("speed_mps"), 0.5, 2.0, "m/s")
    participant = entry.get("participant")
    if "file" in entry:
        extra = sorted({"seed", "gains"} & set(entry))
        if extra:
            raise InputError(f"{where}.{extra[0]}", "is given with a trial file",
                             "either file or seed and gains")
        if not isinstance(participant, str) or not participant:
            raise InputError(f"{where}.participant", "is missing", "a label for the tables")
        file = (folder / str(entry["file"])).resolve()
        if not file.is_file():
            raise InputError(f"{where}.file", f"{file} does not exist", "a pinid trial file")
        return TrialSpec(participant, speed, file=file)
    if participant not in participants:
        raise InputError(f"{where}.participant", f"{participant!r} is not listed",
                         "a name of [participants] (" + ", ".join(participants) + ")")
    seed = _integer(f"{where}.seed", entry.get("seed"), 0, 2**31 - 1)
    return TrialSpec(participant, speed, seed, _gains(f"{where}.gains", entry.get("gains")))


def _periods(value: Any, duration_s: float) -> tuple[Period, ...]:
    if value is None:
        return (Period(0.0, duration_s),)
    if not isinstance(value, list) or not value:
        raise InputError("periods", "is empty or not a list", "[{start_s = 0.0, end_s = 10.0}]")
    periods = []
    for i, entry in enumerate(value):
        where = f"periods[{i}]"
        if not isinstance(entry, dict):
            raise InputError(where, "is not a table", "{start_s = …, end_s = …}")
        _known(entry, where, ("start_s", "end_s"))
        start = _number(f"{where}.start_s", entry.get("start_s"), 0.0, 3600.0, "s")
        end = _number(f"{where}.end_s", entry.get("end_s"), start + 1.0, 3600.0, "s")
        periods.append(Period(start, end))
    return tuple(periods)


def _identification(table: dict) -> tuple[str, dict, dict]:
    _known(table, "identification", ("swing_path", "gain_bounds", *IDENTIFICATION_KEYS))
    swing_path = _choice("identification.swing_path", table.get("swing_path", "auto"),
                         SWING_PATHS)
    bounds_table = table.get("gain_bounds", {})
    if not isinstance(bounds_table, dict):
        raise InputError("identification.gain_bounds", "is not a table", "P1 = [lo, hi], …")
    _known(bounds_table, "identification.gain_bounds", GAIN_NAMES)
    bounds = {}
    for name, pair in bounds_table.items():
        where = f"identification.gain_bounds.{name}"
        if not isinstance(pair, list) or len(pair) != 2:
            raise InputError(where, f"{pair!r} is not a pair", "[lower, upper]")
        low, high = (_number(where, v, -1e6, 1e6) for v in pair)
        if not low < high:
            raise InputError(where, f"[{low:g}, {high:g}] is empty", "lower < upper")
        bounds[name] = (low, high)
    settings = {}
    for key, kind in IDENTIFICATION_KEYS.items():
        if key not in table:
            continue
        value = table[key]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if type(value) is not kind:
            raise InputError(f"identification.{key}", f"{value!r} is not a {kind.__name__}",
                             f"a {kind.__name__}")
        settings[key] = value
    return swing_path, bounds, settings


def study_from_dict(data: dict, folder: Path = Path(".")) -> Study:
    """Validate the parsed TOML ``data`` (paths relative to ``folder``) into a :class:`Study`."""
    _known(data, "study file", ("study", "solver", "identification", "synthesis", "periods",
                                "participants", "trials"))
    head, solver = _table(data, "study"), _table(data, "solver")
    synthesis = _table(data, "synthesis")
    _known(head, "study", ("name", "seed", "starts"))
    _known(solver, "solver", ("backend", "options"))
    _known(synthesis, "synthesis", ("duration_s", "noise_deg", "belt_std_mps", "periodic_gait",
                                    "ipopt_expand"))
    expand = synthesis.get("ipopt_expand", True)
    if not isinstance(expand, bool):
        raise InputError("synthesis.ipopt_expand", f"{expand!r} is not a bool", "true or false")
    options = solver.get("options", {})
    if not isinstance(options, dict):
        raise InputError("solver.options", "is not a table", "option = value, …")
    participants = _participants(data)
    trials_list = data.get("trials")
    if not isinstance(trials_list, list) or not trials_list:
        raise InputError("trials", "is missing or empty", "at least one [[trials]] entry")
    trials = tuple(_trial(i, t, participants, folder) for i, t in enumerate(trials_list))
    seen: dict[str, int] = {}
    for i, trial in enumerate(trials):
        if trial.trial_id in seen:
            raise InputError(f"trials[{i}]", f"repeats {trial.trial_id} of "
                             f"trials[{seen[trial.trial_id]}]", "one trial per participant "
                             "and speed")
        seen[trial.trial_id] = i
    duration = _number("synthesis.duration_s", synthesis.get("duration_s", 10.0), 1.0, 120.0, "s")
    periods = _periods(data.get("periods"), duration)
    if any(t.synthetic for t in trials):
        for i, period in enumerate(periods):
            if period.end_s > duration + 1e-9:
                raise InputError(f"periods[{i}].end_s", f"{period.end_s:g} s is past the "
                                 f"synthetic trials' end", f"at most synthesis.duration_s = "
                                 f"{duration:g} s")
    swing_path, bounds, settings = _identification(_table(data, "identification"))
    backend = solver.get("backend", "ipopt")
    if not isinstance(backend, str):
        raise InputError("solver.backend", f"{backend!r} is not a name", "ipopt, sqp-osqp")
    name = head.get("name", "study")
    if not isinstance(name, str):
        raise InputError("study.name", f"{name!r} is not a string", "a name")
    return Study(
        name=name, participants=participants, trials=trials,
        seed=_integer("study.seed", head.get("seed", 1), 0, 2**31 - 1),
        starts=_integer("study.starts", head.get("starts", 10), 1, 1000),
        backend=backend, backend_options=dict(options), swing_path=swing_path,
        gain_bounds=bounds, identification=settings, duration_s=duration,
        noise_deg=_number("synthesis.noise_deg", synthesis.get("noise_deg", 0.5), 0, 10, "deg"),
        belt_std_mps=_number("synthesis.belt_std_mps", synthesis.get("belt_std_mps", 0.1),
                             0.0, 0.5, "m/s"),
        periodic_gait=_choice("synthesis.periodic_gait",
                              synthesis.get("periodic_gait", "continuation"), PERIODIC_METHODS),
        ipopt_expand=expand, periods=periods)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file; :class:`InputError` on any defect."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("study", f"{path} does not exist", "a study TOML file") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise InputError("study", f"{path} is not valid TOML ({error})", "a study file") from None
    return study_from_dict(data, path.resolve().parent)
