"""End-to-end identification on synthetic trials with known gains (slow; run by .ci/run).

What is asserted is what pinid achieves today, not yet the identification issue's targets
(P1, P2 within 2 %, PD gains within 10 %): from a start 30–50 % off the truth, P1 and P2 within
5 % (measured 1.0–3.3 %) and R² ≥ 0.99. The PD gains are printed beside the truth but not
asserted: on 10-s trials with 0.5° noise they come out 8–280 % off, often at a bound.
"""

import pytest

from backends import get_backend
from pinid import Participant, table1_participant, write_urdf
from pinid.controller import GAIN_NAMES, Gains
from pinid.identification import identify
from pinid.model import GaitModel
from pinid.synthetic import TRUE_GAINS, make_synthetic_trial

pytestmark = pytest.mark.slow

PARTICIPANTS = {"S1": Participant(1.80, 75.0, "S1", "male"), "F1": table1_participant("F1")}
WRONG = Gains(TRUE_GAINS.P1 * 1.5, TRUE_GAINS.P2 * 0.5, TRUE_GAINS.Kp_hip * 1.5,
              TRUE_GAINS.Kd_hip * 0.7, TRUE_GAINS.Kp_knee * 0.7, TRUE_GAINS.Kd_knee * 1.4)


@pytest.fixture(scope="module", params=sorted(PARTICIPANTS))
def synthetic(request, tmp_path_factory):
    participant = PARTICIPANTS[request.param]
    path = write_urdf(participant, tmp_path_factory.mktemp("id") / f"{participant.name}.urdf")
    model = GaitModel.from_urdf(path)
    made = make_synthetic_trial(model, participant, 1.2, 10.0, TRUE_GAINS, noise_deg=0.5,
                                seed=1)
    return model, made.trial


def test_foot_placement_gains_recovered_from_wrong_start(synthetic):
    model, trial = synthetic
    result = identify(trial, starts=1, seed=1, model=model, initial_gains=[WRONG])
    best = result.best
    assert best is not None, [s.message for s in result.starts]
    truth = TRUE_GAINS.to_dict()
    errors = {n: (best.gains[n] - truth[n]) / truth[n] for n in GAIN_NAMES}
    print({n: f"{100 * e:+.1f} %" for n, e in errors.items()})
    assert abs(errors["P1"]) < 0.05 and abs(errors["P2"]) < 0.05, errors
    assert best.r2 >= 0.99
    assert result.to_dict()["truth"]["gains"] == truth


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
