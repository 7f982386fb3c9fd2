"""sqp-osqp against IPOPT on the gait identification NLP (issue #6).

The pieces of the shared benchmark problem (start gains, cropping, least-squares residuals
that enable Gauss-Newton). The comparison itself on the 10-s identification is measured by
``bench/backends.py --problems gait-id``: sqp-osqp does not reach IPOPT's optimum there yet
(it ends in a different local minimum), so no test claims it.
"""

import casadi as ca
import numpy as np
import pytest

from pinid import benchmark as B
from pinid.identification import tracking_objective
from pinid.synthetic import TRUE_GAINS


def test_start_gains_30_to_50_percent_off_truth():
    start, truth = B.START_GAINS.to_array(), TRUE_GAINS.to_array()
    off = np.abs(start - truth) / np.abs(truth)
    assert np.all((off >= 0.3 - 1e-12) & (off <= 0.5 + 1e-12)), off


def test_crop_trial_keeps_window_and_events(reference_participant):
    n = 101
    time_s = np.linspace(0.0, 2.0, n)
    from pinid.trial import GaitEvents, Trial

    events = {side: GaitEvents(np.array([0.2, 1.3]), np.array([0.8, 1.9]))
              for side in ("r", "l")}
    trial = Trial(reference_participant, time_s, np.full(n, 1.2), np.zeros((n, 9)), events)
    short = B.crop_trial(trial, 1.0)
    assert short.time_s[-1] == pytest.approx(1.0) and len(short.time_s) == 51
    assert short.events["r"].heel_strike_s.tolist() == [0.2]
    assert short.events["r"].toe_off_s.tolist() == [0.8]


@pytest.mark.parametrize("rate_weight", [0.0, 1e-3])
def test_tracking_residuals_reproduce_objective(reference_participant, rate_weight):
    n = 21
    rng = np.random.default_rng(0)
    trial = _trial(reference_participant, n, rng)
    objective = tracking_objective(trial, (3, 4, 5, 6, 7, 8), torque_rate_weight=rate_weight)
    blocks = {"q": ca.DM(rng.standard_normal((9, n))),
              "tau_open": ca.DM(100 * rng.standard_normal((6, n)))}
    f = float(objective(blocks))
    r = objective.residuals(blocks)
    assert float(ca.sumsqr(r)) == pytest.approx(f, rel=1e-12)


def _trial(participant, n, rng):
    from pinid.trial import GaitEvents, Trial

    events = {side: GaitEvents(np.array([0.1]), np.array([0.3])) for side in ("r", "l")}
    return Trial(participant, np.linspace(0.0, 0.4, n), np.full(n, 1.2),
                 0.1 * rng.standard_normal((n, 9)), events)
