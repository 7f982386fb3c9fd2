"""Backend-neutral tests: interface, registry, NLP validation, every backend on HS problems."""

import casadi as ca
import numpy as np
import pytest

from backends import (
    NLP,
    Backend,
    InvalidNLPError,
    Result,
    Status,
    UnknownBackendError,
    available_backends,
    get_backend,
)
from backends import problems as P

BACKENDS = available_backends()


def test_registry_lists_ipopt_and_sqp():
    assert "ipopt" in BACKENDS
    assert "sqp-osqp" in BACKENDS


def test_unknown_backend_lists_names():
    with pytest.raises(UnknownBackendError) as ei:
        get_backend("snopt")
    for name in BACKENDS:
        assert name in str(ei.value)
    assert isinstance(ei.value, ValueError)


def test_get_backend_by_object_and_options():
    b = get_backend("ipopt", tol=1e-6)
    assert isinstance(b, Backend) and b.name == "ipopt"
    assert get_backend(b) is b


@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize("problem", sorted(P.HS_PROBLEMS) + ["rosenbrock"])
def test_known_optima(name, problem):
    tp = getattr(P, problem)()
    res = get_backend(name).solve(tp.nlp)
    assert isinstance(res, Result)
    assert res.status is Status.CONVERGED, res.message
    assert res.converged
    assert res.backend == name
    assert res.objective == pytest.approx(tp.f_star, rel=1e-6, abs=1e-7)
    np.testing.assert_allclose(res.x, tp.x_star, atol=1e-5)
    # IPOPT relaxes bounds by bound_relax_factor (1e-8 relative) by default
    assert res.constraint_violation <= 1e-6
    assert res.iterations > 0 and res.wall_time_s > 0
    assert res.x.shape == (tp.nlp.n,)
    assert res.lam_g.shape == (tp.nlp.m,)
    assert res.lam_x.shape == (tp.nlp.n,)


@pytest.mark.parametrize("name", BACKENDS)
def test_infeasible_reported(name):
    res = get_backend(name).solve(P.infeasible_disc().nlp)
    assert res.status is Status.INFEASIBLE, res.message
    assert res.constraint_violation > 1e-3


@pytest.mark.parametrize("name", BACKENDS)
def test_iteration_limit(name):
    res = get_backend(name, max_iter=2).solve(P.hs071().nlp)
    assert res.status is Status.ITERATION_LIMIT, res.message
    assert not res.converged


@pytest.mark.parametrize("name", BACKENDS)
def test_repeated_and_warm_solves(name):
    b = get_backend(name)
    nlp = P.hs071().nlp
    r1 = b.solve(nlp)
    r2 = b.solve(nlp, x0=r1.x, lam_g0=r1.lam_g, lam_x0=r1.lam_x)
    assert r2.converged, r2.message
    assert r2.objective == pytest.approx(r1.objective, rel=1e-7)
    assert r2.iterations <= r1.iterations


@pytest.mark.parametrize("name", BACKENDS)
def test_mx_and_parameters(name):
    x = ca.MX.sym("x", 2)
    p = ca.MX.sym("p", 2)
    nlp = NLP(
        x=x, f=(x[0] - p[0]) ** 2 + (x[1] - p[1]) ** 2, g=x[0] + x[1],
        lbx=-np.ones(2) * 10, ubx=np.ones(2) * 10, x0=np.zeros(2),
        lbg=np.array([-np.inf]), ubg=np.array([1.0]), p=p, p_value=np.array([2.0, 1.0]),
    )
    res = get_backend(name).solve(nlp)
    assert res.converged, res.message
    np.testing.assert_allclose(res.x, [1.0, 0.0], atol=1e-6)
    assert res.lam_g[0] == pytest.approx(2.0, rel=1e-5)


def test_ipopt_limited_memory():
    res = get_backend("ipopt", hessian_approximation="limited-memory").solve(P.hs071().nlp)
    assert res.converged
    assert res.objective == pytest.approx(17.0140172891563, rel=1e-6)


def _mx_problem() -> NLP:
    y = ca.MX.sym("y", 2)
    return NLP(x=y, f=ca.sumsqr(y - 1) + y[0] ** 4, g=y[0] + y[1], lbx=-np.ones(2),
               ubx=5 * np.ones(2), x0=np.zeros(2), lbg=[-1.0], ubg=[1.0])


def test_ipopt_expands_mx_nlps_to_sx_unless_told_not_to():
    nlp = _mx_problem()
    results = {}
    for expand, kind in ((None, "SXFunction"), (False, "MXFunction")):
        backend = get_backend("ipopt", expand=expand)
        results[expand] = backend.solve(nlp)
        assert results[expand].converged
        assert backend._solver(nlp, False).get_function("nlp_hess_l").class_name() == kind
    np.testing.assert_allclose(results[None].x, results[False].x, atol=1e-9)


class _ShiftedSquare(ca.Callback):
    """(x − 3)², evaluated in Python: a node no symbolic expansion can look into."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.construct("shifted_square", {"enable_fd": True})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def eval(self, arg):
        return [(arg[0] - 3) ** 2]


def test_ipopt_solves_an_mx_nlp_with_a_python_callback():
    square = _ShiftedSquare()
    x = ca.MX.sym("x")
    nlp = NLP(x=x, f=square(x), g=x, lbx=[-10.0], ubx=[10.0], x0=[0.0], lbg=[-5.0], ubg=[5.0])
    result = get_backend("ipopt", hessian_approximation="limited-memory").solve(nlp)
    assert result.converged, result.message
    assert result.x[0] == pytest.approx(3.0, abs=1e-6)


def test_ipopt_builds_solver_once():
    b = get_backend("ipopt")
    nlp = P.hs035().nlp
    b.solve(nlp)
    s1 = b._solver(nlp, False)
    b.solve(nlp, x0=np.ones(3))
    assert b._solver(nlp, False) is s1


@pytest.mark.parametrize("name", BACKENDS)
def test_solver_failure_does_not_raise(name):
    x = ca.SX.sym("x")
    nlp = NLP(x=x, f=ca.sqrt(x - 1), g=ca.SX(0, 1), lbx=[-10.0], ubx=[10.0], x0=[-5.0],
              lbg=[], ubg=[])
    res = get_backend(name, max_iter=20).solve(nlp)
    assert isinstance(res, Result)
    assert res.status is Status.FAILED or not res.converged


# --------------------------------------------------------------- NLP validation
def _good(**kw):
    x = ca.SX.sym("x", 2)
    d = dict(x=x, f=ca.sumsqr(x), g=x[0] + x[1], lbx=[-1, -1], ubx=[1, 1], x0=[0, 0],
             lbg=[0], ubg=[1])
    d.update(kw)
    return d


@pytest.mark.parametrize(
    "field, value",
    [
        ("lbx", [-1, -1, -1]),
        ("ubx", [1]),
        ("x0", [np.nan, 0.0]),
        ("x0", [np.inf, 0.0]),
        ("lbg", [np.nan]),
        ("ubg", [1, 2]),
        ("lbx", [2, -1]),  # lbx > ubx
        ("lbg", [5]),  # lbg > ubg
        ("f", ca.SX.sym("y", 2)),
        ("x", 3.0),
        ("stage_sizes", (1, 2)),
        ("p_value", [1.0]),
    ],
)
def test_invalid_nlp_names_field(field, value):
    with pytest.raises(InvalidNLPError) as ei:
        NLP(**_good(**{field: value}))
    assert ei.value.field == field
    assert field in str(ei.value)
    assert isinstance(ei.value, ValueError)


def test_invalid_start_names_argument():
    nlp = NLP(**_good())
    with pytest.raises(InvalidNLPError) as ei:
        get_backend("ipopt").solve(nlp, x0=[1.0, 2.0, 3.0])
    assert ei.value.field == "x0"


def test_nlp_without_constraints_ok():
    nlp = NLP(**_good(g=ca.SX(0, 1), lbg=[], ubg=[]))
    assert nlp.m == 0


def test_backends_survive_pickling_for_worker_processes():
    import pickle

    for name in available_backends():
        backend = pickle.loads(pickle.dumps(get_backend(name, max_iter=200)))
        result = backend.solve(P.hs071().nlp)
        assert result.status is Status.CONVERGED
