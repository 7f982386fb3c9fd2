"""End-to-end identification on synthetic trials with known gains (slow; run by .ci/run).

10 s at 1.2 m/s, 0.5° noise.

- pinid's default formulation (knotted torques, contact-phase rows, fixed-gain stage) on S1
  from one start 30–50 % off: P1 and P2 within 2 %, the four PD gains within 10 % (measured:
  P1 −0.4 %, P2 +0.2 %, Kp/Kd hip +1.4 %/−3.4 %, Kp/Kd knee −8.3 %/−9.1 %, RMS 0.465° — the
  same optimum as a solve started at the exact truth). One start, because each takes 8–15 min.
- the paper's formulation (per-node torques, no contact rows, torque-rate prior 0.1) on two
  participants, best of three starts: P1 and P2 within 3 %, R² ≥ 0.99 (measured: F1 +2.0 %,
  −0.4 %; S1 +1.0 %, −0.2 %). On F1 the default formulation does worse (one start: knee gains
  27–38 % off, RMS 0.563°): F1's predictive gait is a crouched toe-walk on its joint limits.
"""

import pytest

from backends import get_backend
from pinid import Participant, table1_participant, write_urdf
from pinid.controller import GAIN_NAMES, Gains
from pinid.identification import IdentificationSettings, identify
from pinid.model import GaitModel
from pinid.synthetic import TRUE_GAINS, make_synthetic_trial

pytestmark = pytest.mark.slow

PARTICIPANTS = {"S1": Participant(1.80, 75.0, "S1", "male"), "F1": table1_participant("F1")}
WRONG = [Gains(*(TRUE_GAINS.to_array() * factors)) for factors in (
    (1.5, 0.5, 1.5, 0.7, 0.7, 1.4), (0.5, 1.5, 0.7, 1.4, 1.5, 0.7), (1.4, 1.4, 0.6, 0.6, 1.3, 1.3))]


PAPER = IdentificationSettings(torque_knot_interval=None, contact_margin_bw=None,
                               torque_rate_weight=0.1, fixed_gain_stage=False)


def _trial(participant, folder, torque_knot_interval):
    model = GaitModel.from_urdf(write_urdf(participant, folder / f"{participant.name}.urdf"))
    made = make_synthetic_trial(model, participant, 1.2, 10.0, TRUE_GAINS, noise_deg=0.5,
                                seed=1, torque_knot_interval=torque_knot_interval)
    return model, made.trial


@pytest.fixture(scope="module", params=sorted(PARTICIPANTS))
def synthetic(request, tmp_path_factory):
    """A trial whose open-loop torques are free per node (for the paper's formulation)."""
    return _trial(PARTICIPANTS[request.param], tmp_path_factory.mktemp("id"), None)


def _errors(gains):
    truth = TRUE_GAINS.to_dict()
    return {n: (gains[n] - truth[n]) / truth[n] for n in GAIN_NAMES}


def test_default_formulation_recovers_every_gain(tmp_path):
    model, trial = _trial(PARTICIPANTS["S1"], tmp_path, 5)
    result = identify(trial, starts=1, seed=1, model=model, initial_gains=WRONG[:1])
    best = result.best
    assert best is not None, [s.message for s in result.starts]
    errors = _errors(best.gains)
    print(f"RMS {best.rms_deg:.3f}°", {n: f"{100 * e:+.1f} %" for n, e in errors.items()})
    assert abs(errors["P1"]) < 0.02 and abs(errors["P2"]) < 0.02, errors
    for name in ("Kp_hip", "Kd_hip", "Kp_knee", "Kd_knee"):
        assert abs(errors[name]) < 0.10, (name, errors)
    assert best.r2 >= 0.99


def test_foot_placement_gains_recovered_from_wrong_starts(synthetic):
    model, trial = synthetic
    result = identify(trial, starts=3, seed=1, model=model, initial_gains=WRONG, workers=2,
                      settings=PAPER)
    for start in result.starts:
        print(start.seed, start.status, f"RMS {start.rms_deg:.3f}°",
              {n: f"{100 * (start.gains[n] / TRUE_GAINS.to_dict()[n] - 1):+.1f} %"
               for n in start.gains})
    best = result.best
    assert best is not None, [s.message for s in result.starts]
    errors = _errors(best.gains)
    print({n: f"{100 * e:+.1f} %" for n, e in errors.items()})
    assert abs(errors["P1"]) < 0.03 and abs(errors["P2"]) < 0.03, errors
    assert best.r2 >= 0.99
    assert result.to_dict()["truth"]["gains"] == TRUE_GAINS.to_dict()


def test_same_seed_same_result_and_honest_iteration_limit(synthetic):
    model, trial = synthetic
    limited = get_backend("ipopt", max_iter=15)

    def run():
        data = identify(trial, starts=1, seed=7, model=model, backend=limited).to_dict()
        for start in data["starts"]:
            start.pop("wall_time_s")
        return data

    first = run()
    assert first == run()
    assert first["starts"][0]["status"] == "iteration_limit"
    assert first["best"] is None and first["similar_best"]["count"] == 0
