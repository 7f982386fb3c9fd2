"""Synthetic perturbed trials: belt profile and phases (the full ``pinid synth`` is checked in
``test_identification_default.py``, whose identification uses its trial)."""

import numpy as np
import pytest

from pinid.phases import phase_schedule
from pinid.synthetic import belt_speed_profile
from pinid.trial import GaitEvents


def test_belt_profile_is_smooth_with_requested_spread():
    time_s = np.linspace(0.0, 10.0, 501)
    belt = belt_speed_profile(time_s, 1.2, 0.1, seed=3)
    assert np.std(belt) == pytest.approx(0.1, rel=1e-9)
    assert belt[0] == pytest.approx(1.2) and belt[-1] == pytest.approx(1.2)
    spectrum = np.abs(np.fft.rfft(belt - belt.mean()))
    frequencies = np.fft.rfftfreq(len(belt), time_s[1])
    assert spectrum[frequencies > 3.0].sum() < 0.05 * spectrum.sum()  # band-limited
    assert not np.allclose(belt, belt_speed_profile(time_s, 1.2, 0.1, seed=4))


def test_phase_schedule_nodes_follow_events():
    time_s = np.linspace(0.0, 2.0, 101)  # h = 0.02 s
    events = {"r": GaitEvents(np.array([0.105, 1.205]), np.array([0.751])),
              "l": GaitEvents(np.array([0.65]), np.array([0.195, 1.31]))}
    schedule = phase_schedule(time_s, events)
    sides = [(s.side, s.start, s.end) for s in schedule.swings]
    assert sides == [("l", 9, 33), ("r", 37, 61)]  # toe-off: floor, heel strike: ceil
    assert schedule.contact["r"][6] and not schedule.contact["r"][5]
    assert not schedule.contact["r"][38] and schedule.contact["r"][61]
    assert schedule.progress["r"][49] == pytest.approx((49 - 37) / 24)
    assert schedule.time_left_s["l"][20] == pytest.approx(13 * 0.02)
    active = schedule.torque_active()
    assert not active[0, 40] and not active[1, 40] and active[2, 40] and active[3, 40]
