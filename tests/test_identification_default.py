"""S1 end to end: ``pinid synth`` makes a 10-s trial, checked to be dynamically consistent
(slow; run by .ci/run), and pinid's default identification formulation recovers its gains from
a start 30–50 % off the truth (slow too).

The trial: a generic 1.80 m, 75 kg man, 10 s at 1.2 m/s, 0.5° noise, seed 1, made by the
command a user runs. The identification: knotted open-loop torques, contact-phase rows, a
fixed-gain stage before the gains are freed; one start (the first of ``WRONG``). Asserted: P1,
P2 within 2 %, R² ≥ 0.99, every PD gain not on a bound within three of its standard errors.
F1 (the default starts a user gets) is in ``test_identification.py``. The same start with every
stage solved by sqp-osqp must recover the gains too, at an RMS within 2 % of IPOPT's.
``bench/identify.py`` measures the time and iterations of this identification.
"""

import subprocess
import sys

import numpy as np
import pytest
from _identification_cases import WRONG, assert_recovered

from pinid.identification import identify
from pinid.model import GaitModel
from pinid.phases import phase_schedule
from pinid.trial import load_trial


@pytest.fixture(scope="module")
def synthesized(tmp_path_factory):
    """(stdout of ``pinid synth``, the trial it wrote)."""
    folder = tmp_path_factory.mktemp("s1")
    out = subprocess.run(
        [sys.executable, "-P", "-m", "pinid.cli", "synth", "--height", "1.80", "--mass", "75",
         "--name", "S1", "--speed", "1.2", "--duration", "10", "--seed", "1", "-o",
         "trial.json"], capture_output=True, text=True, cwd=folder)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout, load_trial(folder / "trial.json")


@pytest.mark.slow
def test_synth_command_makes_a_dynamically_consistent_trial(synthesized, reference_urdf):
    stdout, trial = synthesized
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
    assert "standard errors the identification can reach at 0.5° noise" in stdout


@pytest.fixture(scope="module")
def ipopt_identification(synthesized, reference_urdf):
    """(trial, model, the identification by IPOPT from the first wrong start)."""
    _, trial = synthesized
    model = GaitModel.from_urdf(reference_urdf)
    return trial, model, identify(trial, starts=1, seed=1, model=model,
                                  initial_gains=WRONG[:1])


@pytest.mark.slow
def test_default_formulation_recovers_gains_from_a_wrong_start(ipopt_identification):
    trial, model, result = ipopt_identification
    assert_recovered(result, trial, model)


@pytest.mark.slow
def test_sqp_osqp_recovers_gains_from_the_same_wrong_start(ipopt_identification):
    """The same identification with every stage solved by sqp-osqp (its interior phase keeps
    the first iterates off the bounds; without it the SQP can end in another minimum):
    converged, recovered, RMS within 2 % of IPOPT's."""
    trial, model, ipopt = ipopt_identification
    result = identify(trial, starts=1, seed=1, model=model, initial_gains=WRONG[:1],
                      backend="sqp-osqp")
    assert result.starts[0].status == "converged", result.starts[0].message
    assert_recovered(result, trial, model)
    assert result.best.rms_deg <= 1.02 * ipopt.best.rms_deg
