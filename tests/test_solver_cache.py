"""Built solvers shared between NLPs of one structure (backends.cache)."""

import casadi as ca
import numpy as np
import pytest

from backends import NLP, get_backend
from backends.cache import SolverCache, shared_solvers, structure_key


def _rosenbrock(x0, lbx=-5.0, scale=100.0, p_value=1.0) -> NLP:
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p")
    return NLP(x=x, f=(p - x[0]) ** 2 + scale * (x[1] - x[0] ** 2) ** 2, g=x[0] + x[1],
               lbx=[lbx, lbx], ubx=[5, 5], x0=x0, lbg=[-10], ubg=[10], p=p, p_value=[p_value])


@pytest.fixture
def fresh_cache():
    entries = shared_solvers.max_entries
    shared_solvers.clear()
    shared_solvers.hits = shared_solvers.misses = 0
    yield shared_solvers
    shared_solvers.clear()
    shared_solvers.max_entries = entries


def test_same_structure_same_key_whatever_start_bounds_and_parameters():
    a = _rosenbrock([0, 0])
    b = _rosenbrock([1.5, -2], lbx=-4.0, p_value=0.5)
    assert structure_key(a) == structure_key(b)
    assert structure_key(a) != structure_key(_rosenbrock([0, 0], scale=10.0))


def test_starts_share_one_built_solver_and_keep_their_own_answers(fresh_cache):
    backend = get_backend("ipopt")
    first = backend.solve(_rosenbrock([0, 0]))
    # Another NLP object of the same structure, another start and parameter: no new build.
    second = get_backend("ipopt").solve(_rosenbrock([-1.2, 1], p_value=0.5))
    assert (fresh_cache.misses, fresh_cache.hits) == (1, 1)
    assert first.converged and second.converged
    np.testing.assert_allclose(first.x, [1.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(second.x, [0.5, 0.25], atol=1e-6)  # its own p, not the first's
    # Other options build their own solver.
    get_backend("ipopt", tol=1e-6).solve(_rosenbrock([0, 0]))
    assert fresh_cache.misses == 2


def test_sharing_off_and_eviction(fresh_cache):
    fresh_cache.max_entries = 0
    get_backend("ipopt").solve(_rosenbrock([0, 0]))
    get_backend("ipopt").solve(_rosenbrock([0, 0]))
    assert (fresh_cache.misses, fresh_cache.hits, len(fresh_cache)) == (2, 0, 0)
    cache = SolverCache(max_entries=2)
    for key in "abc":
        cache.get(key, lambda key=key: key.upper())
    assert len(cache) == 2 and cache.get("a", lambda: "new") == "new"  # "a" was evicted
    with pytest.raises(ValueError, match="max_entries"):
        SolverCache(max_entries=-1)


def test_identification_backend_stops_early_and_polishes_by_default_for_ipopt():
    from backends.polish import PolishedBackend
    from pinid.identification import ACCEPTABLE_STOP, identification_backend
    from pinid.identification.backend import POLISH_MAX_ITERATIONS

    full = identification_backend(acceptable_stop=False)
    assert "acceptable_tol" not in full.ipopt_options  # every stage to tol in one solve
    early = identification_backend()
    assert isinstance(early, PolishedBackend)
    for name, value in ACCEPTABLE_STOP.items():
        assert early.early.ipopt_options[name] == value
        assert name not in early.polish.ipopt_options  # the polish goes to IPOPT's tol
    assert early.polish.ipopt_options["max_iter"] == POLISH_MAX_ITERATIONS
    capped = identification_backend("ipopt", acceptable_stop=True, max_iter=50,
                                    acceptable_tol=1e-6)
    assert capped.early.ipopt_options["max_iter"] == 50
    assert capped.early.ipopt_options["acceptable_tol"] == 1e-6
    assert capped.polish.ipopt_options["max_iter"] == 50
    given = get_backend("ipopt")
    assert identification_backend(given) is given
    assert identification_backend("sqp-osqp").name == "sqp-osqp"
    assert not isinstance(identification_backend("sqp-osqp"), PolishedBackend)
    with pytest.raises(ValueError, match="acceptable_stop"):
        identification_backend("sqp-osqp", acceptable_stop=True)


def test_an_acceptable_stop_is_polished_to_tol_from_its_own_point(fresh_cache):
    from backends.polish import PolishedBackend

    loose = {"acceptable_tol": 1e3, "acceptable_iter": 1, "acceptable_constr_viol_tol": 1e3,
             "acceptable_dual_inf_tol": 1e10, "acceptable_compl_inf_tol": 1e3}
    early = get_backend("ipopt", tol=1e-12, **loose)
    nlp = _rosenbrock([-1.2, 1.0])
    stopped = early.solve(nlp)
    assert stopped.stats["return_status"] == "Solved_To_Acceptable_Level"
    assert abs(stopped.x[0] - 1.0) > 1e-3  # stopped far from the optimum
    result = PolishedBackend(early, get_backend("ipopt")).solve(nlp)
    assert result.converged and result.stats["return_status"] == "Solve_Succeeded"
    np.testing.assert_allclose(result.x, [1.0, 1.0], atol=1e-6)
    assert result.iterations > stopped.iterations and "polished" in result.message
    # A polish that fails hands back the early answer, saying so.
    failed = PolishedBackend(early, get_backend("ipopt", max_iter=0)).solve(nlp)
    np.testing.assert_array_equal(failed.x, stopped.x)
    assert "the polish from there ended iteration_limit" in failed.message


def test_other_options_reuse_the_built_oracle_and_derivatives(fresh_cache):
    nlp = _rosenbrock([0, 0])
    exact, loose = get_backend("ipopt"), get_backend("ipopt", tol=1e-6)
    assert exact.solve(nlp).converged and loose.solve(nlp).converged
    first, second = exact._cache[nlp][False], loose._cache[nlp][False]
    assert first is not second  # options differ: two solvers ...
    assert hash(first.oracle()) == hash(second.oracle())  # ... one graph
    for name in ("nlp_hess_l", "nlp_jac_g", "nlp_grad_f"):
        assert hash(first.get_function(name)) == hash(second.get_function(name))
    # A quasi-Newton sibling has no Hessian to lend; an exact solver after it makes its own.
    fresh_cache.clear()
    quasi = get_backend("ipopt", hessian_approximation="limited-memory")
    assert quasi.solve(nlp).converged
    result = get_backend("ipopt", tol=1e-10).solve(nlp)
    assert result.converged and result.iterations < 30
    np.testing.assert_allclose(result.x, [1.0, 1.0], atol=1e-8)
