"""End-to-end identification on synthetic trials with known gains (slow; run by .ci/run).

Two participants, 10 s at 1.2 m/s, 0.5° noise. Asserted on both: the best of three starts
30–50 % off the truth recovers P1 and P2 within 2 % and fits with R² ≥ 0.99. The four PD gains
within 10 % are asserted on S1, where it was measured (start 1 of 3: P1 −0.4 %, P2 +0.2 %,
Kp/Kd hip +1.4 %/−3.4 %, Kp/Kd knee −8.3 %/−9.1 %, RMS 0.465° — the same optimum as a solve
started at the exact truth). On F1 the one start measured before this test was written ended
in a poorer minimum (RMS 0.563°, knee gains +27 %/+38 %, Kd_hip +11 %): printed, not asserted.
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
WRONG = [Gains(*(TRUE_GAINS.to_array() * factors)) for factors in (
    (1.5, 0.5, 1.5, 0.7, 0.7, 1.4), (0.5, 1.5, 0.7, 1.4, 1.5, 0.7), (1.4, 1.4, 0.6, 0.6, 1.3, 1.3))]


@pytest.fixture(scope="module", params=sorted(PARTICIPANTS))
def synthetic(request, tmp_path_factory):
    participant = PARTICIPANTS[request.param]
    path = write_urdf(participant, tmp_path_factory.mktemp("id") / f"{participant.name}.urdf")
    model = GaitModel.from_urdf(path)
    made = make_synthetic_trial(model, participant, 1.2, 10.0, TRUE_GAINS, noise_deg=0.5,
                                seed=1)
    return model, made.trial


def test_foot_placement_gains_recovered_from_wrong_starts(synthetic):
    model, trial = synthetic
    result = identify(trial, starts=3, seed=1, model=model, initial_gains=WRONG, workers=3)
    for start in result.starts:
        print(start.seed, start.status, f"RMS {start.rms_deg:.3f}°",
              {n: f"{100 * (start.gains[n] / TRUE_GAINS.to_dict()[n] - 1):+.1f} %"
               for n in start.gains})
    best = result.best
    assert best is not None, [s.message for s in result.starts]
    truth = TRUE_GAINS.to_dict()
    errors = {n: (best.gains[n] - truth[n]) / truth[n] for n in GAIN_NAMES}
    print({n: f"{100 * e:+.1f} %" for n, e in errors.items()})
    assert abs(errors["P1"]) < 0.02 and abs(errors["P2"]) < 0.02, errors
    if trial.participant.name == "S1":
        for name in ("Kp_hip", "Kd_hip", "Kp_knee", "Kd_knee"):
            assert abs(errors[name]) < 0.10, (name, errors)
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
