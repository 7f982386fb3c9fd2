"""F1's 10-s trial identified with every stage solved by sqp-osqp (slow; run by .ci/run), from
the first of the three wrong starts (gains 30–50 % off the truth), pinid's default formulation.

The SQP's interior phase must keep it in the truth's basin: with a looser phase tolerance
(IPOPT's 10 mu per barrier problem) it can converge in another minimum, and the test fails
there. Asserted: converged, recovered (P1, P2 within 2 %, each PD gain within three expected
standard errors or on a bound), RMS under 1.5 × the noise.
"""

import pytest
from _identification_cases import F1, WRONG, assert_recovered, synthetic_trial

from pinid.identification import identify

pytestmark = pytest.mark.slow


def test_sqp_osqp_recovers_f1_from_a_wrong_start():
    model, trial = synthetic_trial(F1)
    result = identify(trial, starts=1, seed=1, model=model, initial_gains=WRONG[:1],
                      backend="sqp-osqp")
    start = result.starts[0]
    print(start.status, start.iterations, f"{start.wall_time_s:.0f} s", f"RMS {start.rms_deg:.3f}°")
    assert start.status == "converged", start.message
    assert_recovered(result, trial, model)
    assert result.best.rms_deg < 1.5 * 0.5
