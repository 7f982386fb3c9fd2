"""The default synthetic cohort: Table 1's nine participants at 0.8, 1.2 and 1.6 m/s.

True gains are drawn per participant and speed around what the gait paper found (section 3,
Fig. 3): P1 about 0.7, rising slightly with speed; P2 about 0.85, falling with speed; the swing
PD gains scattered around pinid's synthetic defaults, inside the identification bounds. They
are written into the study file, so the truth is explicit and editable.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pinid.errors import InputError

from . import pipeline
from .spec import ParticipantSpec, Period, Study, TrialSpec, study_from_dict

TABLE1_SPEEDS_MPS: tuple[float, ...] = (0.8, 1.2, 1.6)
REFERENCE_SPEED_MPS = 1.2
P1_AT_REFERENCE, P1_SLOPE_PER_MPS = 0.70, 0.10
"""P1 at 1.2 m/s and its rise per m/s (a small increase with speed, gait paper Fig. 3)."""
P2_AT_REFERENCE, P2_SLOPE_PER_MPS = 0.85, -0.40
"""P2 at 1.2 m/s and its change per m/s (a large decrease with speed, gait paper Fig. 3)."""
PARTICIPANT_SPREAD = {"P1": 0.04, "P2": 0.05}
"""Standard deviation of each participant's offset from the cohort's line."""
TRIAL_SPREAD = 0.01
"""Standard deviation of each trial's P1 and P2 around its participant's line."""
PD_SPREAD = 0.10
"""Relative standard deviation (log-normal) of each participant's PD gains."""
BOUND_MARGIN = 0.05
"""PD gains are kept this fraction of the bound inside the identification bounds."""


def draw_true_gains(participants: Sequence[str], speeds_mps: Sequence[float], seed: int
                    ) -> dict[tuple[str, float], dict[str, float]]:
    """True gains of every (participant, speed), reproducible for ``seed``."""
    rng = np.random.default_rng(seed)
    pd_centre = pipeline.default_true_gains()
    bounds = pipeline.default_gain_bounds()
    gains = {}
    for name in participants:
        offset = {g: rng.normal(0.0, s) for g, s in PARTICIPANT_SPREAD.items()}
        pd = {}
        for gain in ("Kp_hip", "Kd_hip", "Kp_knee", "Kd_knee"):
            low, high = bounds[gain]
            value = pd_centre[gain] * float(np.exp(rng.normal(0.0, PD_SPREAD)))
            margin = BOUND_MARGIN * (high - low)
            pd[gain] = float(round(np.clip(value, low + margin, high - margin)))
        for speed in speeds_mps:
            change = speed - REFERENCE_SPEED_MPS
            p1 = P1_AT_REFERENCE + P1_SLOPE_PER_MPS * change + offset["P1"]
            p2 = P2_AT_REFERENCE + P2_SLOPE_PER_MPS * change + offset["P2"]
            gains[(name, speed)] = {
                "P1": round(p1 + rng.normal(0.0, TRIAL_SPREAD), 3),
                "P2": round(p2 + rng.normal(0.0, TRIAL_SPREAD), 3), **pd}
    return gains


def paper_periods(duration_s: float) -> tuple[Period, ...]:
    """The three periods of the gait paper's S5 for a main period of ``duration_s``: period
    1 = [0, D], period 2 = [0, 2D] (contains period 1), period 3 = [2D, 3D] (apart from both)."""
    return (Period(0.0, duration_s), Period(0.0, 2 * duration_s),
            Period(2 * duration_s, 3 * duration_s))


def table1_study(participants: Sequence[str] | None = None,
                 speeds_mps: Sequence[float] = TABLE1_SPEEDS_MPS, duration_s: float = 10.0,
                 periods: bool = True, starts: int = 10, seed: int = 1,
                 name: str = "table1") -> Study:
    """The synthetic Table-1 cohort (all nine participants unless ``participants`` names some)
    at ``speeds_mps``; with ``periods``, the paper's three periods (S5; the trials are then
    3 × longer)."""
    table1 = pipeline.table1_participants()
    chosen = list(participants) if participants else list(table1)
    for name_ in chosen:
        if name_ not in table1:
            raise InputError("participants", f"{name_!r} is not in Table 1", ", ".join(table1))
    if len(set(speeds_mps)) != len(speeds_mps) or not speeds_mps:
        raise InputError("speeds_mps", f"{list(speeds_mps)} is empty or repeats a speed",
                         "distinct speeds")
    truth = draw_true_gains(chosen, speeds_mps, seed)
    windows = paper_periods(duration_s) if periods else (Period(0.0, duration_s),)
    trials = tuple(TrialSpec(p, float(v), seed=index + 1, gains=truth[(p, v)])
                   for index, (p, v) in enumerate((p, v) for p in chosen for v in speeds_mps))
    specs = {p: ParticipantSpec(p, table1[p].sex, table1[p].height_m, table1[p].mass_kg)
             for p in chosen}
    study = Study(name=name, participants=specs, trials=trials, seed=seed, starts=starts,
                  duration_s=max(w.end_s for w in windows), periods=windows)
    return study_from_dict(study.to_dict())  # the same checks as a file gets
