"""The informed start on a synthetic trial whose gains are known (slow: makes a 6-s trial).

Measured (S1, 1.80 m, 75 kg, 1.2 m/s, 6 s, 0.5° noise, seed 1): P1 +10.0 %, P2 −6.4 %, foot
placement residual 17.7 mm; the swing PD fit explains none of the inverse-dynamics torques, so
the PD gains take the fallback. Making the trial takes about 2 CPU minutes.
"""

import pytest

from pinid import Participant
from pinid.identification.informed import PD_FALLBACK, gain_errors_percent, informed_gains
from pinid.model import GaitModel
from pinid.swing_path import SwingPath
from pinid.synthetic import TRUE_GAINS, make_synthetic_trial

pytestmark = pytest.mark.slow


def test_informed_foot_placement_gains_are_near_the_truth():
    participant = Participant(1.80, 75.0, "S1", "male")
    model = GaitModel.from_participant(participant)
    trial = make_synthetic_trial(model, participant, 1.2, 6.0, TRUE_GAINS, seed=1).trial
    start = informed_gains(trial, model, SwingPath.from_dict(trial.truth["swing_path"]))
    errors = gain_errors_percent(start.gains, trial.truth["gains"])
    print(errors, start.summary())
    assert abs(errors["P1"]) < 15.0 and abs(errors["P2"]) < 10.0, errors
    assert start.foot_placement.steps >= 8
    assert start.foot_placement.residual_rms_m < 0.03
    assert start.diagnostics["pd_fallback"] == ["hip", "knee"]
    assert start.gains.Kp_hip == pytest.approx(PD_FALLBACK["Kp_hip"])
