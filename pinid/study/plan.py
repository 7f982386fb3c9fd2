"""What a study computes and under which keys: periodic gaits → trials → starts.

Every task's key is a hash of everything that determines its result — the participant, the
trial's speed, seed, truth and synthesis settings (or the trial file's bytes), the period, the
start's seed, the solver and identification settings, and pinid's version — so a finished
result is found again by content, and a changed setting only changes the keys it affects.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from typing import Any

from .pipeline import PINID_VERSION
from .spec import Study, TrialSpec

KEY_LENGTH = 24
"""Hexadecimal digits of a key (96 bits of SHA-256)."""


def content_key(payload: Any) -> str:
    """SHA-256 of the canonical JSON of ``payload`` (sorted keys), shortened."""
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()[:KEY_LENGTH]


def file_digest(path) -> str:
    """SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def start_seed(study_seed: int, trial_id: str, start_index: int) -> int:
    """Seed of start ``start_index`` of a trial: independent of the trials' order and the
    same on every period (each period is started from the same random gains)."""
    text = f"{study_seed}:{trial_id}:{start_index}".encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:4], "big") % 2**31


@dataclass(frozen=True)
class TrialTask:
    """A trial: synthesized from a periodic gait (``periodic_key``) or read from its file."""

    key: str
    trial_id: str
    periodic_key: str | None


@dataclass(frozen=True)
class StartTask:
    """One identification start on one period of one trial."""

    key: str
    trial_id: str
    period_index: int
    start_index: int
    seed: int


@dataclass(frozen=True)
class Plan:
    """Every task of a study with its key, in the study's order."""

    study: Study
    periodic: dict[str, TrialSpec]
    trials: dict[str, TrialTask]
    starts: tuple[StartTask, ...]

    def trial_spec(self, trial_id: str) -> TrialSpec:
        return next(t for t in self.study.trials if t.trial_id == trial_id)

    def to_dict(self) -> dict[str, Any]:
        return {"pinid_version": PINID_VERSION,
                "periodic": {k: t.trial_id for k, t in self.periodic.items()},
                "trials": {i: asdict(t) for i, t in self.trials.items()},
                "starts": [asdict(s) for s in self.starts]}


def _periodic_key(study: Study, trial: TrialSpec) -> str:
    return content_key({"task": "periodic-gait", "pinid": PINID_VERSION,
                        "participant": study.participants[trial.participant].to_dict(),
                        "speed_mps": trial.speed_mps, "method": study.periodic_gait})


def _trial_key(study: Study, trial: TrialSpec, periodic_key: str | None) -> str:
    if not trial.synthetic:
        return content_key({"task": "trial-file", "pinid": PINID_VERSION,
                            "sha256": file_digest(trial.file)})
    return content_key({"task": "synthetic-trial", "pinid": PINID_VERSION,
                        "periodic": periodic_key, "participant": trial.participant,
                        "gains": trial.gains, "seed": trial.seed,
                        "duration_s": study.duration_s, "noise_deg": study.noise_deg,
                        "belt_std_mps": study.belt_std_mps, "backend": study.backend,
                        "ipopt_expand": study.ipopt_expand})


def identification_payload(study: Study) -> dict[str, Any]:
    """What, besides trial, period and seed, determines a start's result."""
    return {"backend": study.backend, "options": study.backend_options,
            "swing_path": study.swing_path,
            "gain_bounds": {k: list(v) for k, v in sorted(study.gain_bounds.items())},
            "identification": study.identification}


def make_plan(study: Study) -> Plan:
    """Keys of every periodic gait, trial and start of ``study``."""
    periodic: dict[str, TrialSpec] = {}
    trials: dict[str, TrialTask] = {}
    starts = []
    settings = identification_payload(study)
    for trial in study.trials:
        periodic_key = None
        if trial.synthetic:
            periodic_key = _periodic_key(study, trial)
            periodic.setdefault(periodic_key, trial)
        task = TrialTask(_trial_key(study, trial, periodic_key), trial.trial_id, periodic_key)
        trials[trial.trial_id] = task
        for p, period in enumerate(study.periods):
            for k in range(study.starts):
                seed = start_seed(study.seed, trial.trial_id, k)
                key = content_key({"task": "start", "pinid": PINID_VERSION, "trial": task.key,
                                   "period_s": [period.start_s, period.end_s], "seed": seed,
                                   **settings})
                starts.append(StartTask(key, trial.trial_id, p, k, seed))
    return Plan(study, periodic, trials, tuple(starts))
