"""The default starts at the slow and the fast belt speed (slow; run by .ci/run). 10-s synthetic
trials, 0.5° noise, seed 1, the default true gains: a 1.62 m, 54 kg walker at 0.8 m/s and a 1.70
m, 62 kg walker at 1.6 m/s (the 1.2-m/s case is F1 in ``test_identification.py``). Two starts as
``pinid identify`` makes them; asserted: the trial recovered (P1, P2 within 2 %, each PD gain
within three of the standard errors expected at the truth, or on a bound).

``python bench/basins.py --trials 1.62:54:0.8 1.70:62:1.6 --duration 10 --starts 2
--strategies informed`` runs the same starts and measures them.
"""

import pytest
from _identification_cases import assert_recovered

from pinid import Participant
from pinid.identification import identify
from pinid.model import GaitModel
from pinid.synthetic import make_synthetic_trial

pytestmark = pytest.mark.slow


@pytest.mark.parametrize(("height_m", "mass_kg", "belt_speed_mps"),
                         [(1.62, 54.0, 0.8), (1.70, 62.0, 1.6)])
def test_default_starts_recover_the_gains_at_slow_and_fast_walking(height_m, mass_kg,
                                                                   belt_speed_mps):
    participant = Participant(height_m, mass_kg, f"B{height_m:.2f}_{mass_kg:.0f}")
    model = GaitModel.from_participant(participant)
    trial = make_synthetic_trial(model, participant, belt_speed_mps, 10.0, seed=1).trial
    result = identify(trial, starts=2, seed=1, model=model)
    for start in result.starts:
        print(start.seed, start.status, start.iterations, f"{start.wall_time_s:.0f} s",
              f"RMS {start.rms_deg:.3f}°")
    assert result.starts_from == "informed"
    assert_recovered(result, trial, model)
    assert result.best.rms_deg < 1.5 * 0.5
