"""Predictive periodic gait (slow: IPOPT continuations and direct solves, about a minute each)."""

import numpy as np
import pytest

from pinid import table1_participant
from pinid.conventions import GRAVITY_MPS2
from pinid.model import GaitModel
from pinid.periodic import mirror, periodic_gait, periodic_trial


@pytest.fixture(scope="module")
def model(reference_urdf):
    return GaitModel.from_urdf(reference_urdf)


@pytest.mark.slow
def test_periodic_gaits_are_human_like(model, reference_participant):
    weight = model.mass_kg * GRAVITY_MPS2
    cadences = []
    for speed in (0.8, 1.2, 1.6):
        gait = periodic_gait(model, speed)
        assert gait.status == "converged"
        cadences.append(gait.cadence_steps_per_min)
        assert 85 <= gait.cadence_steps_per_min <= 135
        assert 0.95 <= gait.peak_vertical_grf_bw(weight) <= 1.45
        assert 0.4 * speed < gait.step_length_m < 0.8 * speed + 0.2
        # symmetric and periodic: the end is the mirrored start
        assert np.allclose(gait.q[1:, -1], mirror(gait.q[:, 0])[1:], atol=1e-8)
        assert abs(gait.q[0, -1] - gait.q[0, 0]) < 1e-8  # average speed zero on the treadmill
        trial = periodic_trial(model, gait, reference_participant, cycles=2)
        for side in ("r", "l"):
            assert len(trial.events[side].heel_strike_s) >= 2  # the foot lifts and lands
    assert cadences[0] < cadences[1] < cadences[2]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["F1", "M3"])
def test_table1_bodies_walk_heel_to_toe(name, tmp_path):
    """The continuation alone ends F1 and M3 in a crouched toe-walk (ankle 36–50°, on its
    plantarflexion limit; knee never below 22° for F1) at about 12 % more effort."""
    participant = table1_participant(name)
    model = GaitModel.from_participant(participant)
    gait = periodic_gait(model, 1.2)
    assert gait.info["start"] == "direct"
    ankle, knee = np.degrees(gait.q[5]), np.degrees(gait.q[4])
    assert ankle.min() < -15.0 and ankle.max() < 20.0  # dorsiflexed in stance, off the limit
    assert knee.min() < 10.0  # the stance knee straightens
