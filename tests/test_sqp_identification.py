"""sqp-osqp against IPOPT on the gait identification NLP (issue #6).

The pieces of the shared benchmark problem (start gains, cropping, least-squares residuals
that enable Gauss-Newton), and slow comparisons on a 2-s crop and on the 10-s problem from
the near start. From the same x0 the two solvers end in *different* local minima of this
nonconvex NLP, each a KKT point the other solver accepts: sqp-osqp's is lower on the 2-s
crop and, from the near start, on the 10-s problem (0.16 %); from the far start of
``bench/nlp_backends.py --problems gait-id`` it is higher with :data:`pinid.benchmark.SQP_OPTIONS`
(0.732 against 0.526, Kp_hip 507 against 1849) and lower with the defaults, whose interior
phase keeps the first iterates off the bounds (0.4202, Kp_hip 903). The slow tests check what
can be checked: each solver confirms the other's
optimum (IPOPT warm-started at sqp-osqp's point stays there; sqp-osqp started at IPOPT's x
converges to IPOPT's optimum), to 1e-6 in the objective and 1e-4 in the gains.
"""

import casadi as ca
import numpy as np
import pytest

from backends import Status, get_backend
from pinid import benchmark as B
from pinid.collocation import LeastSquares
from pinid.identification import Formulation, tracking_objective
from pinid.synthetic import TRUE_GAINS


@pytest.mark.parametrize("name, low, high", [("START_GAINS", 0.3, 0.5),
                                              ("NEAR_START_GAINS", 0.075, 0.125)])
def test_start_gains_off_truth(name, low, high):
    start, truth = getattr(B, name).to_array(), TRUE_GAINS.to_array()
    off = np.abs(start - truth) / np.abs(truth)
    assert np.all((off >= low - 1e-12) & (off <= high + 1e-12)), off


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
    q, tau = rng.standard_normal((9, n)), 100 * rng.standard_normal((6, n))
    terms = tracking_objective(trial, Formulation(torque_rate_weight=rate_weight))(
        {"q": ca.DM(q), "tau_open": ca.DM(tau)})
    squares = LeastSquares.of(terms)
    f = float(squares.f)
    # the objective's definition: mean squares of the leg-angle error (deg) and of the torques
    rate = np.diff(tau[:, 1:], axis=1) * trial.sample_rate_hz / 1000.0
    expected = (0.99 * np.mean(np.degrees(q[3:] - trial.q.T[3:]) ** 2)
                + 0.01 * 1e-4 * np.mean(tau**2) + rate_weight * np.sum(rate**2) / (6 * n))
    assert f == pytest.approx(expected, rel=1e-12)
    assert float(ca.sumsqr(squares.residuals)) == pytest.approx(f, rel=1e-12)
    assert squares.rows["tracking"] == slice(0, 6 * n)
    assert ("torque_rate" in squares.rows) == (rate_weight > 0)


def _trial(participant, n, rng):
    from pinid.trial import GaitEvents, Trial

    events = {side: GaitEvents(np.array([0.1]), np.array([0.3])) for side in ("r", "l")}
    return Trial(participant, np.linspace(0.0, 0.4, n), np.full(n, 1.2),
                 0.1 * rng.standard_normal((n, 9)), events)


def _agree(problem, a, b):
    fa, fb = a.objective, b.objective
    ga, gb = B.gains_of(problem, a.x), B.gains_of(problem, b.x)
    assert abs(fa - fb) <= 1e-6 * abs(fa), (fa, fb)
    assert np.all(np.abs(ga - gb) <= 1e-4 * np.abs(ga)), (ga, gb)


def _confirm_each_other(problem):
    """IPOPT and sqp-osqp from the problem's x0; each confirms the other's optimum."""
    nlp = problem.nlp
    ipopt = get_backend("ipopt").solve(nlp)
    assert ipopt.converged, ipopt.message
    sqp = get_backend("sqp-osqp", **B.SQP_OPTIONS)

    # from the benchmark's x0: converged on the scaled KKT test (not the acceptable level)
    res = sqp.solve(nlp)
    assert res.status is Status.CONVERGED and "acceptable" not in res.message, res.message
    assert res.constraint_violation <= 1e-6
    assert res.stats["profile"]["direct_steps"] > 0  # the direct KKT path did the work
    # ... a KKT point that IPOPT, warm-started there, accepts at once
    check = get_backend("ipopt").solve(nlp, x0=res.x, lam_g0=res.lam_g, lam_x0=res.lam_x)
    assert check.converged and check.iterations <= 3, (check.message, check.iterations)
    _agree(problem, check, res)

    # from IPOPT's optimum (x only, no multipliers) sqp-osqp converges to that optimum
    back = sqp.solve(nlp, x0=ipopt.x)
    assert back.status is Status.CONVERGED and "acceptable" not in back.message, back.message
    _agree(problem, ipopt, back)
    return ipopt, res


@pytest.mark.slow
def test_sqp_and_ipopt_confirm_each_others_optimum_2s():
    _confirm_each_other(B.identification_benchmark(2.0))


@pytest.mark.slow
def test_sqp_and_ipopt_confirm_each_others_optimum_10s_near_start():
    """The 10-s identification from gains 7.5-12.5 % off: sqp-osqp converges (34 iterations
    measured, IPOPT 97) to a neighbouring minimum 0.16 % below IPOPT's (Kp_hip 4 % apart)."""
    problem = B.identification_benchmark(10.0, start_gains=B.NEAR_START_GAINS)
    ipopt, sqp = _confirm_each_other(problem)
    assert sqp.objective <= ipopt.objective * (1 + 1e-6)  # not a worse local minimum
