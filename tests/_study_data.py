"""Small fabricated trials and start results for the fast study tests (no solves)."""

from __future__ import annotations

import numpy as np

from pinid.anthropometry import table1_participant
from pinid.trial import GaitEvents, Trial

STRIDE_S = 1.1
SWING_S = 0.4


def fabricated_trial(participant: str = "F1", duration_s: float = 6.0, speed_mps: float = 1.2,
                     seed: int = 0) -> Trial:
    """A walking-like trial at 50 Hz: sinusoidal leg angles, a right swing every 1.1 s
    (0.4 s long), the left half a stride later; no dynamics behind it."""
    rng = np.random.default_rng(seed)
    time_s = np.linspace(0.0, duration_s, int(round(50 * duration_s)) + 1)
    phase = 2 * np.pi * time_s / STRIDE_S
    q = np.zeros((len(time_s), 9))
    q[:, 1] = 0.9 + 0.01 * np.cos(2 * phase)
    q[:, 2] = 0.05
    for offset, (hip, knee, ankle) in ((0.0, (3, 4, 5)), (np.pi, (6, 7, 8))):
        q[:, hip] = 0.35 * np.sin(phase + offset)
        q[:, knee] = 0.5 + 0.4 * np.sin(phase + offset + 1.0)
        q[:, ankle] = 0.1 * np.sin(phase + offset - 0.5)
    q[:, 2:] += rng.normal(0.0, 0.002, q[:, 2:].shape)
    events = {}
    for side, shift in (("r", 0.2), ("l", 0.2 + STRIDE_S / 2)):
        toe_off = np.arange(shift, duration_s - 1e-9, STRIDE_S)
        heel_strike = toe_off + SWING_S
        events[side] = GaitEvents(heel_strike[heel_strike < duration_s], toe_off)
    belt = speed_mps + 0.05 * np.sin(2 * np.pi * time_s / 3.0)
    return Trial(table1_participant(participant), time_s, belt, q, events,
                 truth={"gains": {"P1": 0.7, "P2": 0.85, "Kp_hip": 1200.0, "Kd_hip": 150.0,
                                  "Kp_knee": 800.0, "Kd_knee": 120.0}},
                 name=f"{participant}_fabricated_{speed_mps:.1f}")
