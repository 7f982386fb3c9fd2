"""Identification of a synthetic F1 trial with the default starts a user gets, same-seed
reproducibility and honest iteration limits (slow; run by .ci/run). 10 s at 1.2 m/s, 0.5°
noise, pinid's default formulation (open-loop torques on knots every 0.1 s and on both sides of
every phase change, contact-phase rows, a fixed-gain stage).

Two starts, as ``pinid identify`` makes them: the informed estimate (least-squares P1, P2; the
PD gains at the bounds' geometric centre, since 0.5° noise leaves the swing PD fit without
information) and a copy with the same P1, P2 and the PD gains moved by 25 %. Measured
(``python bench/basins.py --trials 1.72:64.5:1.2 --duration 10 --starts 2 --strategies
informed``, 2 cores shared): the informed start converged after 800 iterations, 380–556 s, RMS
0.441° (the truth's own 0.510°), P1 −0.25 %, P2 −0.13 %, Kp/Kd hip +20.7 %/−2.8 %, Kp/Kd knee
−26.4 %/−16.7 % (on its bound), every PD gain within 1.2 of the standard errors expected at the
truth; the copy reached the same minimum (every gain within 0.3 %) but ended at IPOPT's
3,000-iteration limit (1480 s). Copies that also moved P1, P2 by 5 % ended in a poorer minimum
(RMS 0.986°); without the knots at the phase changes neither start reached the truth's basin
(RMS 0.60–0.68°, Kp_knee +261 %). Asserted: the trial recovered (P1, P2 within 2 %, each PD gain
within three expected standard errors or on a bound), RMS under 1.5 × the noise, the
lowest-RMS converged start kept.
"""

import pytest
from _identification_cases import F1, assert_recovered, synthetic_trial

from backends import get_backend
from pinid.identification import expected_standard_errors, identify
from pinid.synthetic import TRUE_GAINS

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def synthetic():
    """F1's trial, open-loop torques on knots every 0.1 s (as the default formulation's)."""
    return synthetic_trial(F1)


def test_default_starts_recover_the_gains_as_far_as_the_noise_allows(synthetic):
    """First the linearised standard errors at the truth, 0.5° noise on 10 s: P1, P2 are
    pinned far below 2 % (under 1 %), while the PD gains' are a tenth to a third of their
    values, so 10 % on the PD gains is beyond what such a trial holds, whatever the solver.
    Then what ``pinid identify`` does by default: two starts, the informed
    estimate and a copy perturbed around it, the best kept. (One test, not two: a third test
    in this file reorders pytest-xdist's schedule so that two long files queue on one
    worker.)"""
    model, trial = synthetic
    errors = expected_standard_errors(trial, model)
    relative = {n: errors[n] / TRUE_GAINS.to_dict()[n] for n in errors}
    print({n: f"{100 * e:.2f} %" for n, e in relative.items()})
    assert relative["P1"] < 0.01 and relative["P2"] < 0.01
    assert 0.07 < relative["Kd_hip"] < 0.28 and 0.15 < relative["Kp_knee"] < 0.40
    # half the noise, half the standard errors (the linearisation is exact in the noise)
    halved = expected_standard_errors(trial, model, noise_deg=0.25)
    assert halved["Kp_knee"] == pytest.approx(errors["Kp_knee"] / 2, rel=1e-9)

    result = identify(trial, starts=2, seed=1, model=model)
    for start in result.starts:
        print(start.seed, start.status, start.iterations, f"{start.wall_time_s:.0f} s",
              f"RMS {start.rms_deg:.3f}°")
    assert result.starts_from == "informed" and len(result.starts) == 2
    converged = [s for s in result.starts if s.converged]
    assert result.best.rms_deg == min(s.rms_deg for s in converged)
    assert_recovered(result, trial, model)
    assert result.best.rms_deg < 1.5 * 0.5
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
