"""A small walking trial made at test time, for the data-format tests (about 5 s to make).

A periodic gait of the reference body (20 nodes per step, minimum effort) repeated for 2.2 s,
resampled at 50 Hz, with a varying belt speed. It is a kinematic fixture (the belt speed does
not drive its dynamics) with the model's own contact forces, enough for file formats.
"""

from __future__ import annotations

import numpy as np

from pinid import Participant
from pinid.conventions import GRAVITY_MPS2
from pinid.model import GaitModel
from pinid.trial import Trial

SAMPLE_S = 0.02  # one sample of the 50-Hz trials


def walking_trial() -> Trial:
    """The fixture trial, without angle noise."""
    from pinid.periodic import gait_events, periodic_trial, solve_periodic_gait

    participant = Participant(1.80, 75.0, "S1", "male")
    model = GaitModel.from_participant(participant)
    steady = periodic_trial(model, solve_periodic_gait(model, 1.2, nodes=20), participant,
                            cycles=2)
    time_s = np.arange(0.0, steady.duration_s + 1e-9, SAMPLE_S)

    def resample(values):
        return np.column_stack([np.interp(time_s, steady.time_s, c) for c in values.T])

    q = resample(steady.q)
    forces = resample(np.asarray(steady.truth["grf"]["forces"]))
    events = gait_events(time_s, forces.T, model.mass_kg * GRAVITY_MPS2)
    belt = 1.2 + 0.08 * np.sin(2 * np.pi * time_s / 1.3)
    return Trial(participant, time_s, belt, q, events,
                 truth={"grf": {"time_s": time_s, "forces": forces}}, name="walking")
