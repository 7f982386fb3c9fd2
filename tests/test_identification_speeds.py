"""The default starts at the slow and the fast belt speed (slow; run by .ci/run). 10-s synthetic
trials, 0.5° noise, seed 1, the default true gains: a 1.62 m, 54 kg walker at 0.8 m/s and a 1.70
m, 62 kg walker at 1.6 m/s (the 1.2-m/s case is F1 in ``test_identification.py``). Two starts as
``pinid identify`` makes them; asserted: the trial recovered (P1, P2 within 2 %, each PD gain
within three of the standard errors expected at the truth, or on a bound).

Measured with ``python bench/basins.py --trials 1.62:54:0.8 1.70:62:1.6 --duration 10
--starts 2 --strategies informed`` (2-core machine shared with other jobs): at 0.8 m/s both
starts converged to the same minimum (812 and 1791 iterations, 511 s and 965 s), RMS 0.446°
(the truth's own 0.510°), P1 +1.6 %, P2 −0.3 %, every PD gain within 1.5 expected standard
errors or on a bound; at 1.6 m/s the informed start after 2241 iterations, 1535 s, RMS 0.501°,
its copy after 936 iterations, 640 s, RMS 0.453° (kept: P1 +0.3 %, P2 0.0 %, PD gains within
2.4 expected standard errors). This file passed in 1636 s and 1790 s (``pytest -m long -n 2``),
which CI's time budget could not hold beside the 1.2-m/s case; with the node derivatives and
the acceptable stop the two cases took 151 s and 224 s (``pytest -n 2``, beside the wrong-start
test), so CI runs them.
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
