"""What a replay shows: the motion of a trial or of an identification result, and its forces.

:func:`load_replay_source` accepts a trial or result file, a :class:`~pinid.trial.Trial`, an
:class:`~pinid.identification.IdentificationResult`, a trial or result dict, or a ready
:class:`ReplaySource`. Forces along a model motion come from :class:`~pinid.model.GaitModel`'s
contact model (:func:`model_grf`), the one implementation of contact in pinid.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..anthropometry import Participant
from ..conventions import CONTACT_FRAMES
from ..errors import InputError
from ..identification.result import RESULT_FIELDS, RESULT_FORMAT, RESULT_VERSION
from ..io.jsonfile import read_json
from ..trial import FORMAT_NAME as TRIAL_FORMAT
from ..trial import Trial, load_trial, trial_from_dict

if TYPE_CHECKING:
    from ..contact import ContactParameters
    from ..model import GaitModel


GRF_COLUMNS: tuple[str, ...] = tuple(
    f"F{axis}_{frame}" for frame in CONTACT_FRAMES for axis in ("x", "z"))
"""Fx_r_heel, Fz_r_heel, Fx_r_toe, Fz_r_toe, Fx_l_heel, Fz_l_heel, Fx_l_toe, Fz_l_toe."""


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


@dataclass(frozen=True)
class ReplaySource:
    """Everything a replay shows: the main motion, an optional ghost, belt speed, forces."""

    participant: Participant
    model: GaitModel
    motion: Motion
    belt_time_s: np.ndarray
    belt_speed_mps: np.ndarray
    ghost: Motion | None = None
    grf: ForceSeries | None = None
    title: str = "pinid replay"
    kind: str = "trial"  # "trial" or "result"

    @property
    def urdf(self) -> str:
        """The participant's URDF XML (its visuals are what the scene draws)."""
        return self.model.urdf_xml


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
    return _checked_series(field, key, time_s, values, width)


def _checked_series(field: str, key: str, time_s: np.ndarray, values: np.ndarray, width: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    time_s, values = np.asarray(time_s, float), np.asarray(values, float)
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


def _gait_model(participant: Participant, contact: ContactParameters | None = None
                ) -> GaitModel:
    from ..model import GaitModel

    return GaitModel.from_participant(participant, contact)


def _trial_grf(trial: Trial) -> ForceSeries | None:
    grf = (trial.truth or {}).get("grf") if isinstance(trial.truth, dict) else None
    if grf is None:
        return None
    time_s, forces = _series("truth.grf", grf, len(GRF_COLUMNS))
    return ForceSeries(time_s, forces, "trial truth.grf")


def _source_from_trial(trial: Trial) -> ReplaySource:
    return ReplaySource(
        participant=trial.participant, model=_gait_model(trial.participant),
        motion=Motion(np.asarray(trial.time_s, float), np.asarray(trial.q, float)),
        belt_time_s=np.asarray(trial.time_s, float),
        belt_speed_mps=np.asarray(trial.belt_speed_mps, float),
        grf=_trial_grf(trial), title=f"pinid replay: trial {trial.name}", kind="trial")


def _result_trial(trial_file: Any, base_dir: Path, trial: Trial | None) -> Trial:
    """The result's trial: the one given, else its ``trial_file`` (relative to ``base_dir``)."""
    if trial is not None:
        if not isinstance(trial, Trial):
            raise InputError("trial", f"{type(trial).__name__} is not a Trial", "a Trial")
        return trial
    if not isinstance(trial_file, str | os.PathLike) or not str(trial_file):
        raise InputError("trial_file", "is missing from the result",
                         "the path of the result's trial file, or pass trial=Trial")
    path = Path(trial_file)
    path = path if path.is_absolute() else base_dir / path
    if not path.is_file():
        raise InputError("trial_file", f"{path} does not exist", "the result's trial file")
    return load_trial(path)


def _result_source(trial: Trial, participant: Participant, motion: Motion,
                   grf: ForceSeries | None, contact: ContactParameters | None,
                   name: str) -> ReplaySource:
    """The identified motion with the measured one as a ghost; forces from the model if absent."""
    model = _gait_model(participant, contact)
    belt_t, belt_v = np.asarray(trial.time_s, float), np.asarray(trial.belt_speed_mps, float)
    if grf is None:
        forces = model_grf(model, motion, np.interp(motion.time_s, belt_t, belt_v))
        grf = ForceSeries(motion.time_s, forces, "contact model on the identified motion")
    return ReplaySource(
        participant=participant, model=model, motion=motion,
        belt_time_s=belt_t, belt_speed_mps=belt_v,
        ghost=Motion(np.asarray(trial.time_s, float), np.asarray(trial.q, float)),
        grf=grf, title=f"pinid replay: identification {name} (ghost: measured)", kind="result")


def _source_from_result_dict(data: dict, base_dir: Path, name: str,
                             trial: Trial | None = None) -> ReplaySource:
    if data.get("version") != RESULT_VERSION:
        raise InputError("version", f"{data.get('version')!r} is unsupported",
                         str(RESULT_VERSION))
    unknown = sorted(set(data) - set(RESULT_FIELDS))
    if unknown:
        raise InputError(unknown[0], "is not a field of a pinid identification result (the "
                         "replay builds the body from the participant)", ", ".join(RESULT_FIELDS))
    trial = _result_trial(data.get("trial_file"), base_dir, trial)
    participant = (Participant.from_dict(data["participant"]) if data.get("participant")
                   else trial.participant)
    best = data.get("best")
    if not isinstance(best, dict):
        raise InputError("best", "is missing", "an object with the identified trajectory")
    motion = Motion(*_series("best.trajectory", best.get("trajectory"), 9))
    grf = None
    if best.get("grf") is not None:
        grf = ForceSeries(*_series("best.grf", best["grf"], len(GRF_COLUMNS)),
                          "result best.grf")
    return _result_source(trial, participant, motion, grf,
                          _contact_parameters(data.get("contact")), name)


def _source_from_result(result, base_dir: Path, trial: Trial | None) -> ReplaySource:
    """From an :class:`~pinid.identification.IdentificationResult` object."""
    best = result.best
    if best is None or best.q is None:
        raise InputError("result.best", "is missing (no start converged)",
                         "a result with a converged start")
    trial = _result_trial(result.trial_file, base_dir, trial)
    participant = result.participant or trial.participant
    time_s, q = _checked_series("best.trajectory", "q", result.time_s, best.q, 9)
    grf = None
    if best.grf is not None:
        grf = ForceSeries(*_checked_series("best.grf", "forces", time_s, best.grf,
                                           len(GRF_COLUMNS)), "result best.grf")
    return _result_source(trial, participant, Motion(time_s, q), grf, None, result.trial_name)


def _contact_parameters(data: Any) -> ContactParameters | None:
    from ..contact import ContactParameters

    if data is None:
        return None
    if not isinstance(data, dict):
        raise InputError("contact", "is not an object", "ContactParameters fields")
    try:
        return ContactParameters(**data)
    except TypeError as error:
        raise InputError("contact", str(error), "ContactParameters fields") from None


def model_grf(model: GaitModel, motion: Motion, belt_speed_mps: np.ndarray) -> np.ndarray:
    """Contact-model forces (n × 8, :data:`GRF_COLUMNS`) along a model motion (N).

    ``model.contact_forces`` at each sample with backward-difference velocities, the velocities
    of the backward-Euler collocation: along an identified trajectory these are the forces the
    model applied (the first sample takes the second one's velocity). Do not use this on
    measured angles: the penetration of noisy kinematics is meaningless.
    """
    q = np.asarray(motion.q, float)
    n = len(q)
    v = np.diff(q, axis=0) / np.diff(motion.time_s)[:, None]
    v = np.concatenate([v[:1], v], axis=0)
    belt = np.broadcast_to(np.asarray(belt_speed_mps, float), (n,))
    forces = np.array(model.contact_forces.map(n)(q.T, v.T, belt[None, :]))  # 2 × 4n
    # Sample k is columns 4k..4k+3; each column (F_x, F_z) of one contact point.
    return forces.reshape(2, n, len(CONTACT_FRAMES)).transpose(1, 2, 0).reshape(n, -1)


def load_replay_source(source: Any, base_dir: str | os.PathLike | None = None,
                       trial: Trial | None = None) -> ReplaySource:
    """What to replay: a trial or result file, a ``Trial``, an ``IdentificationResult``, a
    trial or result dict, or a :class:`ReplaySource` (returned as is).

    A result replays its identified motion with its trial's measured motion as a ghost; the
    trial is ``trial`` if given, else the result's ``trial_file`` (relative paths resolve
    against the result file's folder, or ``base_dir`` for a dict or object; default: the
    current folder). Ground reaction forces come from the result's ``best.grf`` (else the
    contact model along the identified motion, :func:`model_grf`, with the result's
    ``contact`` parameters or the defaults) or, for a trial, from ``truth.grf``; a trial
    without stored forces gets no arrows (the contact model on measured angles would be
    meaningless).
    """
    base = Path(base_dir or ".")
    if isinstance(source, ReplaySource):
        return source
    if isinstance(source, Trial):
        return _source_from_trial(source)
    if isinstance(source, dict):
        if source.get("format") == RESULT_FORMAT:
            return _source_from_result_dict(source, base, "result", trial)
        return _source_from_trial(trial_from_dict(source))
    if isinstance(source, str | os.PathLike):
        return _source_from_file(Path(source), trial)
    from ..identification import IdentificationResult

    if isinstance(source, IdentificationResult):
        return _source_from_result(source, base, trial)
    raise InputError("source", f"{type(source).__name__} cannot be replayed",
                     "a trial or result file, a Trial, an IdentificationResult or a dict")


def _source_from_file(path: Path, trial: Trial | None) -> ReplaySource:
    data = read_json(path, "path")  # a regular file (never blocks on a pipe), strict JSON
    kind = data.get("format") if isinstance(data, dict) else None
    if kind == RESULT_FORMAT:
        return _source_from_result_dict(data, path.parent, path.stem, trial)
    if kind == TRIAL_FORMAT:
        return _source_from_trial(trial_from_dict(data, source=path.name))
    raise InputError("format", f"{path} is neither a pinid trial nor an identification result",
                     f'"{TRIAL_FORMAT}" or "{RESULT_FORMAT}"')
