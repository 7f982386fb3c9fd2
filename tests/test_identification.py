"""Identification of a synthetic F1 trial from three wrong starts, same-seed reproducibility and
honest iteration limits (slow; run by .ci/run). 10 s at 1.2 m/s, 0.5° noise, pinid's default
formulation (knotted open-loop torques, contact-phase rows, a fixed-gain stage).

Best of three starts 30–50 % off the truth (P1, P2 at ±40–50 %), one after another. Measured
(IPOPT on the expanded SX graph): start 1 RMS 0.463°, P1 −0.1 %, P2 +0.0 %, Kp/Kd hip
+7.1 %/−6.0 %, Kp/Kd knee −7.8 %/−15.7 %, 618 iterations; starts 2 and 3 end in poor local
minima (RMS 4.56° and 5.71°, gains 25–125 % off), so the lowest RMS picks start 1. The three
take 16 min one after another (948 s in a clean-clone run). Asserted on the best: P1, P2
within 2 %, hip gains within 10 %, knee gains within 25 %, every gain not on a bound within
three of its standard errors. The knee's 10 % of issue #5 is below what the trial holds
(standard errors at the truth 13–26 %, asserted in the same test). S1 (one start) is in
``test_identification_default.py``.
"""

import pytest
from _identification_cases import (
    PARTICIPANTS,
    WRONG,
    assert_recovered,
    synthetic_trial,
)

from backends import get_backend
from pinid.identification import expected_standard_errors, identify
from pinid.synthetic import TRUE_GAINS

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """F1's trial, open-loop torques on knots every 0.1 s (as the default formulation's)."""
    return synthetic_trial(PARTICIPANTS["F1"], tmp_path_factory.mktemp("id"), 5)


def test_best_of_three_wrong_starts_recovers_the_gains_as_far_as_the_noise_allows(synthetic):
    """First the linearised standard errors at the truth, 0.5° noise on 10 s (measured P1
    0.51 %, P2 0.23 %, Kp/Kd hip 9.5 %/6.0 %, Kp/Kd knee 25.9 %/13.4 %; S1: 0.55, 0.25, 7.7,
    6.4, 25.4, 13.7 %): P1, P2 are pinned far below 2 %, while 10 % on the knee's PD gains is
    beyond what such a trial holds, whatever the solver. Then three starts 30–50 % off the
    truth. (One test, not two: a third test in this file reorders pytest-xdist's schedule so
    that two long files queue on one worker.)"""
    model, trial = synthetic
    errors = expected_standard_errors(trial, model)
    relative = {n: errors[n] / TRUE_GAINS.to_dict()[n] for n in errors}
    print({n: f"{100 * e:.2f} %" for n, e in relative.items()})
    assert relative["P1"] < 0.01 and relative["P2"] < 0.01
    assert 0.03 < relative["Kd_hip"] < 0.12 and 0.15 < relative["Kp_knee"] < 0.40
    # half the noise, half the standard errors (the linearisation is exact in the noise)
    halved = expected_standard_errors(trial, model, noise_deg=0.25)
    assert halved["Kp_knee"] == pytest.approx(errors["Kp_knee"] / 2, rel=1e-9)

    result = identify(trial, starts=3, seed=1, model=model, initial_gains=WRONG)
    for start in result.starts:
        print(start.seed, start.status, start.iterations, f"{start.wall_time_s:.0f} s",
              f"RMS {start.rms_deg:.3f}°")
    assert len(result.starts) == 3
    converged = [s for s in result.starts if s.converged]
    assert result.best.rms_deg == min(s.rms_deg for s in converged)
    assert_recovered(result)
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
