"""Contact constraints held only where an open-loop fit already has the trial's phase
(``Formulation(contact_rows="agreeing")``)."""

from __future__ import annotations

import numpy as np
import pytest
from _walking import walking_trial

from pinid.closed_loop import _contact_bounds, vertical_loads_bw
from pinid.identification import Formulation
from pinid.identification.informed import backward_velocities
from pinid.identification.start import agreeing_schedule
from pinid.model import GaitModel
from pinid.phases import phase_schedule


@pytest.fixture(scope="module")
def walking():
    return walking_trial()


def test_loads_match_the_trials_own_contact_forces(walking):
    model = GaitModel.from_participant(walking.participant)
    q = walking.q.T
    loads = vertical_loads_bw(model, q, backward_velocities(q, walking.time_s),
                              walking.belt_speed_mps)
    assert loads.shape == (2, len(walking.time_s))
    # Heel-strike and toe-off nodes sit on the threshold; mid-stance carries most of the weight.
    assert loads.max() > 0.8 and loads.min() < 0.05


def test_constraints_only_where_the_motion_agrees(walking):
    model = GaitModel.from_participant(walking.participant)
    schedule = phase_schedule(walking.time_s, walking.events)
    q = walking.q.T.copy()
    v = backward_velocities(q, walking.time_s)
    loads = vertical_loads_bw(model, q, v, walking.belt_speed_mps)
    threshold = Formulation().contact_threshold_bw
    agreeing = agreeing_schedule(schedule, model, q, v, walking.belt_speed_mps, threshold)
    for i, side in enumerate(("r", "l")):
        expected = (loads[i] > threshold) == schedule.contact[side]
        np.testing.assert_array_equal(agreeing.constrained[side], expected)
        assert expected.mean() > 0.8  # the trial's events come from these very forces
    lower, upper = _contact_bounds(agreeing, 0.0, threshold)
    every_lower, every_upper = _contact_bounds(schedule, 0.0, threshold)
    for i, side in enumerate(("r", "l")):
        held = agreeing.constrained[side]
        np.testing.assert_array_equal(lower[i][held], every_lower[i][held])
        np.testing.assert_array_equal(upper[i][held], every_upper[i][held])
        assert np.all(np.isinf(lower[i][~held])) and np.all(np.isinf(upper[i][~held]))


def test_an_unknown_contact_rows_choice_is_refused():
    from pinid.errors import InputError

    with pytest.raises(InputError, match="contact_rows"):
        Formulation(contact_rows="some")
