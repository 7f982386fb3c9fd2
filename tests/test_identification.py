"""Identification of a synthetic F1 trial with the default starts a user gets, same-seed
reproducibility and honest iteration limits (slow; run by .ci/run). 10 s at 1.2 m/s, 0.5°
noise, pinid's default formulation (knotted open-loop torques, contact-phase rows, a
fixed-gain stage).

Two starts, as ``pinid identify`` makes them: the informed estimate (least-squares P1, P2; the
PD gains at the bounds' geometric centre, since 0.5° noise leaves the swing PD fit without
information) and a copy perturbed around it. Measured (trial synthesized on the expanded SX
graph, one process): start 1 843 iterations, 339 s, RMS 0.681°, P1 +0.7 %, P2 +0.1 %; start 2
709 iterations, 354 s, RMS 0.597°, P1 −0.7 %, P2 +0.5 %. Both land in the foot-placement
gains' basin, neither in the PD gains' (Kp_hip −21…−31 %, Kp_knee −38…+261 %; the truth's RMS
is about 0.47°): the default starts give P1 and P2, not the PD gains, on this trial. Asserted:
P1, P2 within 2 %, RMS under 1.5 × the noise (random starts' poor minima lie at 3.5–12°), the
lowest-RMS converged start kept. Recovery of the PD gains from a wrong start is asserted on S1
in ``test_identification_default.py``.
"""

import pytest
from _identification_cases import F1, relative_errors, synthetic_trial

from backends import get_backend
from pinid.identification import expected_standard_errors, identify
from pinid.synthetic import TRUE_GAINS

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def synthetic():
    """F1's trial, open-loop torques on knots every 0.1 s (as the default formulation's)."""
    return synthetic_trial(F1)


def test_default_starts_recover_the_gains_as_far_as_the_noise_allows(synthetic):
    """First the linearised standard errors at the truth, 0.5° noise on 10 s (measured P1
    0.51 %, P2 0.23 %, Kp/Kd hip 9.5 %/6.0 %, Kp/Kd knee 25.9 %/13.4 %): P1, P2 are pinned far
    below 2 %, while 10 % on the knee's PD gains is beyond what such a trial holds, whatever
    the solver. Then what ``pinid identify`` does by default: two starts, the informed
    estimate and a copy perturbed around it, the best kept. (One test, not two: a third test
    in this file reorders pytest-xdist's schedule so that two long files queue on one
    worker.)"""
    model, trial = synthetic
    errors = expected_standard_errors(trial, model)
    relative = {n: errors[n] / TRUE_GAINS.to_dict()[n] for n in errors}
    print({n: f"{100 * e:.2f} %" for n, e in relative.items()})
    assert relative["P1"] < 0.01 and relative["P2"] < 0.01
    assert 0.03 < relative["Kd_hip"] < 0.12 and 0.15 < relative["Kp_knee"] < 0.40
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
    errors = relative_errors(result.best.gains)
    assert abs(errors["P1"]) < 0.02 and abs(errors["P2"]) < 0.02, errors
    assert result.best.rms_deg < 1.5 * 0.5 and result.best.r2 >= 0.99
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
