"""sqp-osqp's interior first phase (log-barrier problems before the SQP proper)."""

import casadi as ca
import numpy as np
import pytest

from backends import NLP, Status, get_backend
from backends import problems as P
from backends.sqp import BarrierOptions, SqpOsqpBackend
from backends.sqp.barrier import BarrierModel, interior_point
from backends.sqp.model import Model


def _bounded_least_squares():
    """min (x0 - 2)^2 + (x1 + 1)^2 + x2^2 s.t. x0 + x1 + x2 = 0.5, 0 <= x0 <= 1,
    -0.5 <= x1 <= 3, x2 free of curvature in g: the solution has x0 and x1 on bounds."""
    x = ca.SX.sym("x", 3)
    return NLP(x=x, f=(x[0] - 2) ** 2 + (x[1] + 1) ** 2 + x[2] ** 2, g=x[0] + x[1] + x[2],
               lbx=np.array([0.0, -0.5, -10.0]), ubx=np.array([1.0, 3.0, 10.0]),
               x0=np.array([0.5, 0.5, 0.0]), lbg=np.array([0.5]), ubg=np.array([0.5]))


def test_schedule_is_ipopts_update():
    """mu <- min(0.2 mu, mu^1.5) from 0.1 while mu >= 1e-3; off at 0."""
    mus = BarrierOptions(barrier_mu_init=0.1).schedule()
    assert mus == pytest.approx([0.1, 0.02, 0.02 ** 1.5])
    assert BarrierOptions(barrier_mu_init=0.0).schedule() == []
    assert BarrierOptions().schedule() == mus  # the default


@pytest.mark.parametrize("field, value", [("barrier_mu_init", -1.0),
                                          ("barrier_mu_factor", 1.5),
                                          ("barrier_mu_power", 2.5),
                                          ("fraction_to_boundary", 1.0),
                                          ("barrier_phase_max_iter", 0)])
def test_bad_barrier_options_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        SqpOsqpBackend(**{field: value})


def test_gn_exact_takes_the_exact_hessian_in_the_interior_phase():
    """With hessian="gn-exact" the phase runs on the exact Hessian (the barrier's curvature
    has no place in the Gauss-Newton pattern); Gauss-Newton then starts the SQP proper."""
    nlp = _bounded_least_squares()
    x = nlp.x
    with_residuals = NLP(x=x, f=nlp.f, g=nlp.g, lbx=nlp.lbx, ubx=nlp.ubx, x0=nlp.x0,
                         lbg=nlp.lbg, ubg=nlp.ubg,
                         residuals=ca.vertcat(x[0] - 2, x[1] + 1, x[2]))
    res = get_backend("sqp-osqp", barrier_mu_init=0.1, hessian="gn-exact").solve(
        with_residuals)
    assert res.status is Status.CONVERGED, res.message
    assert res.x[:2] == pytest.approx([1.0, -0.5], abs=1e-8)
    assert len(res.stats["barrier_phases"]) == 3


def test_hessian_pattern_has_every_diagonal_entry():
    """A variable that enters linearly gets a structural diagonal entry (value 0); the
    other values are CasADi's."""
    nlp = _bounded_least_squares()
    x = ca.SX.sym("x", 3)
    linear = NLP(x=x, f=(x[0] - x[1]) ** 2 + x[2], g=x[0] * x[1], lbx=-np.ones(3),
                 ubx=np.ones(3), x0=np.zeros(3), lbg=np.zeros(1), ubg=np.zeros(1))
    for problem in (nlp, linear):
        model = Model(problem, "exact", True, 400)
        point, lam = np.array([0.3, -0.2, 0.1]), np.array([0.7])
        H = np.zeros((3, 3))
        H[model.H_indices, np.repeat(np.arange(3), np.diff(model.H_indptr))] = \
            model.hess(point, lam)
        exact = ca.Function("h", [problem.x], [ca.hessian(
            problem.f + lam[0] * problem.g, problem.x)[0]])(point).full()
        assert np.allclose(np.triu(H), np.triu(exact), atol=1e-12)
        assert model.h_diagonal.min() >= 0 and model.h_diagonal.size == 3


def test_barrier_model_adds_the_log_barrier():
    nlp = _bounded_least_squares()
    model = Model(nlp, "exact", True, 400)
    mu = 0.3
    bm = BarrierModel(model, nlp.lbx, nlp.ubx, mu)
    x = np.array([0.25, 1.0, -2.0])
    slack = np.concatenate([x - nlp.lbx, nlp.ubx - x])
    f, g = model.fg(x)
    fb, gb = bm.fg(x)
    assert fb == pytest.approx(f - mu * np.log(slack).sum(), rel=1e-12)
    _, grad, _, _ = model.all(x)
    _, gradb, _, _ = bm.all(x)
    expected = -mu / (x - nlp.lbx) + mu / (nlp.ubx - x)
    assert np.allclose(gradb - np.ravel(grad), expected, rtol=1e-12)
    hb = bm.hess(x, np.zeros(1)) - model.hess(x, np.zeros(1))
    assert np.allclose(hb[model.h_diagonal], mu / (x - nlp.lbx) ** 2 + mu / (nlp.ubx - x) ** 2)
    assert bm.fg(np.array([0.0, 1.0, 0.0]))[0] == np.inf  # on a bound: no trial accepts it


def test_interior_point_pushes_off_the_bounds():
    lbx, ubx = np.array([0.0, -np.inf, 5.0, 1.0]), np.array([1.0, 2.0, 5.0, np.inf])
    x = interior_point(np.array([0.0, 2.0, 5.0, -3.0]), lbx, ubx)
    assert x == pytest.approx([0.01, 1.98, 5.0, 1.01])  # the fixed variable stays


def test_interior_phase_then_sqp_solves_to_the_bounds():
    """The phases stay strictly inside; the SQP proper then puts x0 and x1 on their bounds
    with multipliers of the right sign, as without the phase."""
    nlp = _bounded_least_squares()
    plain = get_backend("sqp-osqp").solve(nlp)
    backend = get_backend("sqp-osqp", barrier_mu_init=0.1)
    res = backend.solve(nlp)
    assert plain.converged and res.status is Status.CONVERGED, res.message
    assert res.x == pytest.approx(plain.x, abs=1e-8)
    assert res.x[:2] == pytest.approx([1.0, -0.5], abs=1e-8)
    assert res.lam_x[0] > 0 and res.lam_x[1] < 0  # upper and lower bound active
    phases = res.stats["barrier_phases"]
    assert [mu for mu, _, _ in phases] == pytest.approx(BarrierOptions(0.1).schedule())
    assert res.iterations == sum(it for _, _, it in phases) + \
        sum(1 for e in res.stats["log"] if e["barrier_mu"] == 0.0)
    assert "interior phase" in res.message


def test_interior_phase_keeps_every_iterate_inside(monkeypatch):
    """Every point a phase evaluates is strictly inside the bounds (fraction to the
    boundary); the final SQP may reach them."""
    from backends.sqp import barrier

    seen = []
    original = barrier.BarrierModel.all

    def record(self, x):
        seen.append(np.array(x))
        return original(self, x)

    monkeypatch.setattr(barrier.BarrierModel, "all", record)
    nlp = _bounded_least_squares()
    res = get_backend("sqp-osqp", barrier_mu_init=0.1).solve(nlp)
    assert res.converged and len(seen) >= 3
    free = nlp.lbx < nlp.ubx
    for x in seen:
        assert np.all(x[free] > nlp.lbx[free]) and np.all(x[free] < nlp.ubx[free])


def test_interior_phase_reaches_ipopts_optimum_on_constrained_problems():
    """hs071 (bounds and an inequality) and the 100-node cart-pole: the same optimum as
    IPOPT with the phase on."""
    for nlp in (P.hs071().nlp, P.cartpole_swingup(100).nlp):
        ref = get_backend("ipopt").solve(nlp)
        res = get_backend("sqp-osqp", barrier_mu_init=0.1).solve(nlp)
        assert res.status is Status.CONVERGED, res.message
        assert res.objective == pytest.approx(ref.objective, rel=1e-6)


def test_feasible_start_skips_the_interior_phase():
    """From a start that meets the constraints the phase does not run (unless asked to)."""
    nlp = _bounded_least_squares()
    feasible = np.array([0.5, 0.0, 0.0])
    res = get_backend("sqp-osqp", barrier_mu_init=0.1).solve(nlp, x0=feasible)
    assert res.converged and "barrier_phases" not in res.stats
    forced = get_backend("sqp-osqp", barrier_mu_init=0.1,
                         barrier_infeasible_start_only=False).solve(nlp, x0=feasible)
    assert forced.converged and len(forced.stats["barrier_phases"]) == 3
    assert forced.x == pytest.approx(res.x, abs=1e-8)
