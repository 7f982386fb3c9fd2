"""The periodic gait's optional stance-duration constraints (``stance_percent``)."""

from types import SimpleNamespace

import numpy as np
import pytest

from pinid import Participant
from pinid.conventions import GRAVITY_MPS2
from pinid.errors import InputError
from pinid.events import CONTACT_THRESHOLD_BW
from pinid.model import NQ
from pinid.periodic import (
    STANCE_MARGIN_BW,
    PeriodicGait,
    periodic_gait,
    periodic_trial,
    solve_periodic_gait,
    stance_schedule,
)
from pinid.reference import stance_percent

PARTICIPANT = Participant(height_m=1.80, mass_kg=75.0, name="S1")


def _right_stance(gait: PeriodicGait, mass_kg: float) -> tuple[float, np.ndarray]:
    """Stance (% of the stride) and heel strikes (s) of the right leg of ``gait`` repeated."""
    trial = periodic_trial(SimpleNamespace(mass_kg=mass_kg), gait, PARTICIPANT, cycles=3)
    right = trial.events["r"]
    return stance_percent(right.heel_strike_s, right.toe_off_s), right.heel_strike_s


@pytest.mark.parametrize("stance", [58.0, 62.0, 66.0])
def test_a_gait_loaded_as_scheduled_has_that_stance(stance):
    """Forces just inside the schedule's margins give back, through pinid.events, right heel
    strike at node 0 and toe-off at ``stance`` % within one node."""
    nodes, mass, half = 50, 75.0, 0.55
    weight = mass * GRAVITY_MPS2
    grf = np.zeros((8, nodes))
    for heel, schedule in zip((1, 5), stance_schedule(nodes, stance), strict=True):
        load = CONTACT_THRESHOLD_BW + STANCE_MARGIN_BW * schedule  # free nodes at the threshold
        grf[heel] = grf[heel + 2] = load * weight / 2  # heel and toe share the load
    time_s = np.linspace(0.0, half, nodes)
    gait = PeriodicGait(1.2, time_s, np.zeros((NQ, nodes)), np.zeros((NQ, nodes)),
                        np.zeros((6, nodes)), grf, "converged", 0, 0.0)
    found, strikes = _right_stance(gait, mass)
    assert abs(found - stance) <= 50.0 / (nodes - 1)
    assert np.allclose(strikes, 2 * half * np.arange(len(strikes)))


def test_stance_schedule_frees_the_event_nodes():
    right, left = stance_schedule(11, 60.0)  # the left toe-off falls on node 2 (10 %)
    assert right.tolist() == [0] + [1] * 10
    assert left.tolist() == [1, 1, 0] + [-1] * 7 + [0]


@pytest.mark.parametrize("value", [50.0, 80.0, float("nan")])
def test_stance_percent_is_checked(value):
    with pytest.raises(InputError, match="stance_percent"):
        solve_periodic_gait(None, 1.2, stance_percent=value)  # type: ignore[arg-type]


@pytest.mark.slow
def test_held_stance_is_the_detected_stance(reference_urdf):
    from pinid.model import GaitModel

    model = GaitModel.from_urdf(reference_urdf)
    gait = periodic_gait(model, 1.2, tracking_weight=30.0, stance_percent=62.0)
    found, _ = _right_stance(gait, model.mass_kg)
    assert abs(found - 62.0) <= 2 * 50.0 / (gait.q.shape[1] - 1)  # heel strike: a free node
