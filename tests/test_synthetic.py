"""Synthetic perturbed trials: belt profile, phases, and (slow) the full ``pinid synth``."""

import subprocess
import sys

import numpy as np
import pytest

from pinid.model import GaitModel
from pinid.phases import phase_schedule
from pinid.synthetic import belt_speed_profile
from pinid.trial import GaitEvents, load_trial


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


@pytest.mark.slow
def test_synth_command_makes_a_dynamically_consistent_trial(tmp_path, reference_urdf):
    out = subprocess.run(
        [sys.executable, "-P", "-m", "pinid.cli", "synth", "--height", "1.80", "--mass", "75",
         "--name", "S1", "--speed", "1.2", "--duration", "10", "--seed", "1", "-o",
         "trial.json"], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    trial = load_trial(tmp_path / "trial.json")
    truth = trial.truth
    model = GaitModel.from_urdf(reference_urdf)  # the same body: 1.80 m, 75 kg
    q, v, tau = (np.array(truth[k]) for k in ("q", "v", "tau"))
    h = trial.time_s[1] - trial.time_s[0]
    residual = np.array(model.residual.map(len(q) - 1)(
        q[1:].T, v[1:].T, ((v[1:] - v[:-1]) / h).T, tau[1:].T, trial.belt_speed_mps[1:]))
    assert np.max(np.abs(residual)) <= 1e-6  # N and N m, every node
    assert np.max(np.abs((q[1:] - q[:-1]) / h - v[1:])) < 1e-9
    # foot clearance: both contact points of the swing foot above the ground in every swing
    schedule = phase_schedule(trial.time_s, trial.events)
    positions, _ = model.contact_kinematics.map(len(q))(q.T, v.T)
    heights = np.array(positions)[1].reshape(len(q), 4)
    assert len(schedule.swings) >= 14
    for swing in schedule.swings:
        inner = np.arange(swing.start + 2, swing.end - 1)
        columns = [0, 1] if swing.side == "r" else [2, 3]
        assert heights[np.ix_(inner, columns)].min() > 0.0, swing
    # requested belt spread, noise level, truth recorded
    assert np.std(trial.belt_speed_mps) == pytest.approx(0.1, rel=0.02)
    noise = np.degrees(trial.q[:, 2:] - q[:, 2:])
    assert np.std(noise) == pytest.approx(0.5, rel=0.05)
    assert truth["gains"]["P1"] == 0.7 and truth["seed"] == 1
    assert "standard errors the identification can reach at 0.5° noise" in out.stdout
