"""Identification from wrong starts, same-seed reproducibility and honest iteration limits on a
synthetic F1 trial (slow; run by .ci/run). 10 s at 1.2 m/s, 0.5° noise.

The paper's formulation (per-node torques, no contact rows, torque-rate prior 0.1), best of three
starts 30–50 % off the truth: P1 and P2 within 3 %, R² ≥ 0.99 (measured: P1 +2.0 %, P2 −0.4 %).
On F1 the default formulation does worse (one start: knee gains 27–38 % off, RMS 0.563°): F1's
predictive gait is a crouched toe-walk on its joint limits. S1 with the default formulation is
in ``test_identification_default.py``.
"""

import pytest
from _identification_cases import PARTICIPANTS, WRONG, relative_errors, synthetic_trial

from backends import get_backend
from pinid.identification import IdentificationSettings, identify
from pinid.synthetic import TRUE_GAINS

pytestmark = pytest.mark.slow

PAPER = IdentificationSettings(torque_knot_interval=None, contact_margin_bw=None,
                               torque_rate_weight=0.1, fixed_gain_stage=False)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """F1's trial, open-loop torques free per node (for the paper's formulation)."""
    return synthetic_trial(PARTICIPANTS["F1"], tmp_path_factory.mktemp("id"), None)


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
    errors = relative_errors(best.gains)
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
