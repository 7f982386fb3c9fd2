"""Results of the multi-start identification, their file (JSON) and their printout.

File layout (``"format": "pinid-identification-result"``, version 1): ``backend``, ``trial``
(name), ``trial_file``, ``participant``, ``swing_path``, ``settings`` (the fields of
:class:`~pinid.identification.Formulation` and :class:`~pinid.identification.StartStrategy`),
``best`` (the best start's summary with its ``trajectory`` {time_s, q} and ``grf`` {time_s,
forces}), ``starts`` (every start's summary), ``similar_best`` {count, gain_std_percent},
``truth`` {gains, noise_deg, seed} of a synthetic trial and ``data_noise`` {rms_deg,
per_joint_deg}, the trial's noise level (:func:`~pinid.identification.noise_level_deg`). A start's
summary holds its fit (``r2``, ``rms_deg``, ``r2_per_joint``, ``rms_per_joint_deg``), its gains,
``gains_on_bound`` {gain: "lower" | "upper"} and ``gain_standard_errors`` (None on a bound).
Files written before ``gains_on_bound``, ``rms_per_joint_deg`` and ``data_noise`` load: the flags
are found again from the gains and the stored bounds.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..anthropometry import Participant
from ..conventions import LEG_JOINTS
from ..errors import InputError
from ..gains import GAIN_NAMES
from ..io.atomic import write_text_atomic
from ..swing_path import SwingPath
from .diagnostics import NOISE_DIFFERENCE_ORDER, fit_note, gains_on_bound, pooled_deg
from .formulation import Formulation
from .start import StartStrategy

RESULT_FORMAT = "pinid-identification-result"
RESULT_VERSION = 1
RESULT_FIELDS: tuple[str, ...] = (
    "format", "version", "backend", "trial", "trial_file", "participant", "swing_path",
    "settings", "starts_from", "informed", "best", "starts", "similar_best", "truth",
    "data_noise", "contact")
"""The top-level fields of a result file: what :meth:`IdentificationResult.to_dict` writes,
and ``contact``, the walker's contact parameters a replay reads. The replay refuses any other
field, as trial files do: a body or model given there would be ignored, not replayed."""
SIMILAR_BEST_TOLERANCE = 0.05
"""Starts whose tracking RMS is within this fraction of the best one's are "similar best"."""


@dataclass
class StartResult:
    """One start of the multi-start identification."""

    seed: int
    status: str
    objective: float
    gains: dict[str, float]
    initial_gains: dict[str, float]
    rms_deg: float
    r2: float
    iterations: int
    wall_time_s: float
    message: str
    r2_per_joint: dict[str, float] = field(default_factory=dict)
    q: np.ndarray | None = None
    grf: np.ndarray | None = None
    gain_standard_errors: dict[str, float | None] = field(default_factory=dict)
    """Linearised standard error of each gain (its units) for white angle noise of the fit's
    RMS (:func:`~pinid.identification.gain_standard_errors`); None for a gain on its bound."""
    rms_per_joint_deg: dict[str, float] = field(default_factory=dict)
    """Tracking RMS error (deg) of each leg joint."""
    gains_on_bound: dict[str, str] = field(default_factory=dict)
    """``{gain: "lower" | "upper"}`` for the gains that ended on a bound
    (:func:`~pinid.identification.gains_on_bound`); they have no standard error."""

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def summary(self) -> dict[str, Any]:
        data = asdict(self)
        data.pop("q")
        data.pop("grf")
        return data

    @classmethod
    def from_summary(cls, data: dict[str, Any]) -> StartResult:
        """A start from :meth:`summary` (without its trajectory)."""
        names = {f.name for f in fields(cls)} - {"q", "grf"}
        return cls(**{k: v for k, v in data.items() if k in names})


def fit_metrics(identified: np.ndarray, measured: np.ndarray) -> tuple[float, float, dict]:
    """(R² of the six leg angles stacked, RMS error in degrees, R² per joint); angles n × 6."""
    error = identified - measured
    centred = measured - measured.mean(axis=0)
    r2 = 1.0 - float(np.sum(error**2) / np.sum(centred**2))
    per_joint = {name: 1.0 - float(np.sum(error[:, j] ** 2) / np.sum(centred[:, j] ** 2))
                 for j, name in enumerate(LEG_JOINTS)}
    return r2, float(np.degrees(np.sqrt(np.mean(error**2)))), per_joint


@dataclass
class IdentificationResult:
    """Multi-start identification result (the module docstring gives the file layout)."""

    backend: str
    trial_name: str
    starts: list[StartResult]
    truth: dict[str, Any]
    swing_path: SwingPath
    time_s: np.ndarray
    trial_file: str | None = None
    participant: Participant | None = None
    formulation: Formulation = field(default_factory=Formulation)
    strategy: StartStrategy = field(default_factory=StartStrategy)
    starts_from: str = "given"
    """Where the start gains came from: ``informed``, ``random``, ``truth`` or ``given``."""
    informed: dict[str, Any] | None = None
    """The informed estimate before any NLP (:func:`~pinid.identification.informed_gains`'s
    summary: gains and diagnostics), when the starts were built from it."""
    data_noise_deg: dict[str, float] | None = None
    """White-noise level (deg) of each measured leg angle of the trial
    (:func:`~pinid.identification.noise_level_deg`); None if unknown."""

    @property
    def data_noise_rms_deg(self) -> float | None:
        """The trial's noise level over all six leg angles (deg), comparable to ``rms_deg``."""
        return pooled_deg(self.data_noise_deg) if self.data_noise_deg else None

    def fit_note(self) -> str | None:
        """:func:`~pinid.identification.fit_note` of the best start against the data's noise."""
        best, noise = self.best, self.data_noise_rms_deg
        if best is None or noise is None:
            return None
        return fit_note(best.rms_deg, best.rms_per_joint_deg, noise)

    @property
    def best(self) -> StartResult | None:
        """Lowest tracking RMS among converged starts (None if no start converged)."""
        converged = [s for s in self.starts if s.converged]
        return min(converged, key=lambda s: s.rms_deg) if converged else None

    @property
    def similar_best(self) -> list[StartResult]:
        best = self.best
        if best is None:
            return []
        return [s for s in self.starts if s.converged
                and s.rms_deg <= best.rms_deg * (1 + SIMILAR_BEST_TOLERANCE)]

    def gain_std_percent(self) -> dict[str, float | None]:
        similar = self.similar_best
        if len(similar) < 2:
            return {n: None for n in GAIN_NAMES}
        values = np.array([[s.gains[n] for n in GAIN_NAMES] for s in similar])
        return {n: float(100 * np.std(values[:, i], ddof=1) / abs(np.mean(values[:, i])))
                for i, n in enumerate(GAIN_NAMES)}

    def to_dict(self) -> dict[str, Any]:
        best = self.best
        best_dict = None
        if best is not None:
            best_dict = best.summary() | {
                "trajectory": {"time_s": self.time_s.tolist(), "q": best.q.tolist()},
                "grf": {"time_s": self.time_s.tolist(), "forces": best.grf.tolist()},
            }
        return {
            "format": RESULT_FORMAT,
            "version": RESULT_VERSION,
            "backend": self.backend,
            "trial": self.trial_name,
            "trial_file": self.trial_file,
            "participant": self.participant.to_dict() if self.participant else None,
            "swing_path": self.swing_path.to_dict(),
            "settings": self.formulation.to_dict() | self.strategy.to_dict(),
            "starts_from": self.starts_from,
            "informed": self.informed,
            "best": best_dict,
            "starts": [s.summary() for s in self.starts],
            "similar_best": {"count": len(self.similar_best),
                             "gain_std_percent": self.gain_std_percent()},
            "truth": {"gains": self.truth["gains"], "noise_deg": self.truth.get("noise_deg"),
                      "seed": self.truth.get("seed")} if self.truth.get("gains") else None,
            "data_noise": {"rms_deg": self.data_noise_rms_deg,
                           "per_joint_deg": self.data_noise_deg} if self.data_noise_deg
            else None,
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the result file (JSON) atomically; returns the path."""
        return write_text_atomic(path, json.dumps(self.to_dict(), indent=1))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> IdentificationResult:
        """The result :meth:`to_dict` describes. Only the best start keeps its trajectory and
        forces, and the truth only its gains, noise and seed, as in the file."""
        if not isinstance(data, dict) or data.get("format") != RESULT_FORMAT:
            raise InputError("format", "is not an identification result", RESULT_FORMAT)
        if data.get("version") != RESULT_VERSION:
            raise InputError("version", f"{data.get('version')!r} is unsupported",
                             str(RESULT_VERSION))
        try:
            starts = [StartResult.from_summary(s) for s in data["starts"]]
            settings = data.get("settings") or {}
            result = cls(data["backend"], data["trial"], starts, data.get("truth") or {},
                         SwingPath.from_dict(data["swing_path"]), np.empty(0),
                         data.get("trial_file"),
                         Participant.from_dict(data["participant"]) if data.get("participant")
                         else None, Formulation.from_dict(settings),
                         StartStrategy.from_dict(settings), data.get("starts_from", "given"),
                         data.get("informed"),
                         _data_noise(data.get("data_noise")))
            for start, saved_start in zip(starts, data["starts"], strict=True):
                if "gains_on_bound" not in saved_start:  # a file from before the flags
                    _flag_bounds(start, result.formulation.final_gain_bounds)
        except (KeyError, TypeError) as error:
            raise InputError("result", f"is malformed ({error})",
                             "a file written by IdentificationResult.save") from None
        best, saved = result.best, data.get("best")
        if best is not None and saved:
            result.time_s = np.asarray(saved["trajectory"]["time_s"], float)
            best.q = np.asarray(saved["trajectory"]["q"], float)
            best.grf = np.asarray(saved["grf"]["forces"], float)
        return result

    @classmethod
    def load(cls, path: str | os.PathLike) -> IdentificationResult:
        """Read a result file written by :meth:`save`."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise InputError("result", f"{path} cannot be read ({error})",
                             "a pinid identification-result JSON file") from None
        return cls.from_dict(data)


def _data_noise(saved: Any) -> dict[str, float] | None:
    if not saved:
        return None
    try:
        return {str(name): float(value) for name, value in saved["per_joint_deg"].items()}
    except ValueError:
        raise InputError("data_noise", "holds a value that is not a number",
                         "{rms_deg, per_joint_deg: {joint: deg}}") from None


def _flag_bounds(start: StartResult, bounds: dict[str, tuple[float, float]]) -> None:
    """Set a start's on-bound flags from its gains, and drop those gains' standard errors."""
    start.gains_on_bound = gains_on_bound(start.gains, bounds)
    for name in start.gains_on_bound:
        if name in start.gain_standard_errors:
            start.gain_standard_errors[name] = None


def format_identification(result: IdentificationResult) -> str:
    """The best start's fit (overall and per joint) and gains, each ± its standard error from
    the noise alone or "on lower/upper bound", beside the truth (when the trial has one) and
    the informed estimate the starts began from; the data's noise level and a note when the
    fit is far above it. Or which starts failed and how."""
    best = result.best
    informed = (result.informed or {}).get("gains") or {}
    if best is None:
        text = "no start converged: " + ", ".join(f"seed {s.seed}: {s.status}"
                                                  for s in result.starts)
        if informed:
            text += "\ninformed estimate: " + ", ".join(f"{n} {v:.4g}"
                                                         for n, v in informed.items())
        return text
    truth = (result.truth or {}).get("gains") or {}
    lines = [f"best start: seed {best.seed}, R² {best.r2:.4f}, RMS {best.rms_deg:.2f}°, "
             f"{best.iterations} iterations, {best.wall_time_s:.0f} s "
             f"({len(result.similar_best)} similar best of {len(result.starts)})"]
    for name in GAIN_NAMES:
        line = f"  {name:8s} {best.gains[name]:10.4g}"
        standard_error = best.gain_standard_errors.get(name)
        if name in best.gains_on_bound:
            line += f" {'on ' + best.gains_on_bound[name] + ' bound':<15s}"
        elif standard_error is not None:
            line += f" {'± ' + format(standard_error, '.2g'):<15s}"
        elif name in best.gain_standard_errors:  # not computed (e.g. a singular KKT matrix)
            line += f" {'± n/a':<15s}"
        if name in truth:
            error = 100 * (best.gains[name] - truth[name]) / abs(truth[name])
            line += f"   truth {truth[name]:10.4g}   error {error:+6.2f} %"
        if name in informed:
            line += f"   informed {informed[name]:10.4g}"
        lines.append(line.rstrip())
    lines += _joint_table(best, result.data_noise_deg)
    noise = result.data_noise_rms_deg
    if noise is not None:
        lines.append(f"data noise {noise:.2f}° (from the trial's differences of order "
                     f"{NOISE_DIFFERENCE_ORDER})")
    note = result.fit_note()
    if note:
        lines.append(note)
    return "\n".join(lines)


def _joint_table(best: StartResult, noise_deg: dict[str, float] | None) -> list[str]:
    """Rows R², RMS (deg) and the data's noise (deg) by leg joint (those known)."""
    rows = [("R²", best.r2_per_joint, "8.4f"), ("RMS (°)", best.rms_per_joint_deg, "8.2f"),
            ("noise (°)", noise_deg or {}, "8.2f")]
    rows = [row for row in rows if row[1]]
    if not rows:
        return []
    lines = ["  " + " " * 9 + "".join(f"{joint:>8s}" for joint in LEG_JOINTS)]
    for label, values, spec in rows:
        lines.append(f"  {label:9s}" + "".join(
            format(values[j], spec) if j in values else f"{'n/a':>8s}" for j in LEG_JOINTS))
    return lines
