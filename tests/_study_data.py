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


def fabricated_results(folder, study):
    """Write a results folder for ``study`` as ``pinid study run`` would, with made-up
    starts: on period 1 F1_0.8 has no converged start, M5_0.8 only its first, the rest
    all three (the third 10 % worse than the best, so not similar best); F1_1.2's period-3 start 3
    raised. Returns {start key: result written}."""
    from pinid.study.plan import make_plan
    from pinid.study.store import ResultStore
    from pinid.study.writing import study_toml

    plan = make_plan(study)
    store = ResultStore(folder)
    store.write_plan(plan.to_dict(), study_toml(study))
    for trial_id, task in plan.trials.items():
        spec = plan.trial_spec(trial_id)
        store.write_trial(task.key, fabricated_trial(spec.participant, study.duration_s,
                                                     spec.speed_mps, seed=spec.seed))
    written = {}
    for start in plan.starts:
        spec = plan.trial_spec(start.trial_id)
        if (start.trial_id, start.period_index, start.start_index) == ("F1_1.2", 2, 2):
            store.record_failure(start.key, "start", RuntimeError("boom"),
                                 {"trial_id": start.trial_id})
            continue
        trial = fabricated_trial(spec.participant, study.duration_s, spec.speed_mps,
                                 seed=spec.seed)
        period = study.periods[start.period_index]
        inside = (trial.time_s >= period.start_s) & (trial.time_s <= period.end_s + 1e-9)
        converged = not (start.period_index == 0 and (
            start.trial_id == "F1_0.8" or (start.trial_id == "M5_0.8" and start.start_index)))
        k = start.start_index
        gains = {g: v * (1 + 0.01 * (k + 1) + 0.02 * start.period_index)
                 for g, v in spec.gains.items()}
        rms = 0.5 * (1.0, 1.02, 1.10)[k]
        q = trial.q[inside] + np.radians(0.5) * (k + 1) * 0.1
        result = {"seed": start.seed, "status": "converged" if converged else
                  "iteration_limit", "objective": rms**2, "gains": gains,
                  "initial_gains": spec.gains, "rms_deg": rms, "r2": 0.99 - 0.01 * k,
                  "iterations": 50 + k, "wall_time_s": 10.0 + k, "message": "made up",
                  "r2_per_joint": {}, "gain_standard_errors": {
                      g: 0.01 * abs(v) for g, v in gains.items()},
                  "time_s": trial.time_s[inside].tolist(), "q": q.tolist(),
                  "swing_path": {"forward": [0.0, 0.0, 10.0, -15.0, 6.0],
                                 "lift": [0.0, 0.96, -1.92, 0.96, 0.0]},
                  "peak_memory_mb": 400.0, "cpu_time_s": 9.0,
                  "trial_id": start.trial_id, "period_index": start.period_index,
                  "start_index": start.start_index}
        store.write("starts", start.key, result)
        written[start.key] = result
    return written
