"""Node-by-node derivatives (backends.separable) against CasADi's derivatives of the flat graph."""

import casadi as ca
import numpy as np
import pytest
from scipy import sparse

from backends import NLP, IpoptBackend
from backends.compiled import compiled, compiler
from backends.separable import NodeGroup, SeparableRows, derivative_functions


def _pendulum_nlp(nodes: int = 12, with_parameter: bool = True, shuffled: bool = True):
    """Backward-Euler pendulum swing-up pieces: a node function coupling neighbours, a global
    parameter (gain), an extra flat row, and rows permuted by the row map."""
    h = 0.05
    x = ca.MX.sym("x", 3 * nodes + 1)
    angle, rate, torque = (ca.reshape(x[i * nodes:(i + 1) * nodes], 1, nodes) for i in range(3))
    gain = x[3 * nodes]
    p = ca.MX.sym("p") if with_parameter else None
    damping = p if with_parameter else ca.MX(0.3)
    z, d = ca.SX.sym("z", 7), ca.SX.sym("d", 2)
    a0, w0, a1, w1, u1, k, c = (z[i] for i in range(7))
    node = ca.Function("node", [z, d], [ca.vertcat(
        (a1 - a0) / h - w1,
        (w1 - w0) / h + d[0] * ca.sin(a1) + c * w1 - u1 - k * ca.cos(a1) * (d[1] - a1),
        ca.sin(a1) * w1 ** 2)])
    # Inputs that combine several unknowns (the torque, the last input) exercise the scatter's
    # sums over both sides of the node Hessian.
    inputs = ca.vertcat(angle[:, :-1], rate[:, :-1], angle[:, 1:], rate[:, 1:],
                        torque[:, 1:] + 0.5 * torque[:, :-1] - angle[:, 1:],
                        ca.repmat(gain, 1, nodes - 1),
                        ca.repmat(2 * damping + 0.1 + 0.3 * gain, 1, nodes - 1))
    data = np.vstack([np.full(nodes - 1, 9.81), np.linspace(0, 1, nodes - 1)])
    width = 3 * (nodes - 1)
    order = np.random.default_rng(3).permutation(width) if shuffled else np.arange(width)
    row_map = sparse.csc_matrix((np.ones(width), (np.arange(width), order)), (width, width))
    rows = SeparableRows([NodeGroup(node, inputs, data)], row_map)
    g = ca.vertcat(rows.expression(), angle[0] ** 2 + rate[0] * gain, angle[-1] - np.pi)
    f = ca.sumsqr(torque) + (gain - 1) ** 2 * ca.sumsqr(rate) + ca.sumsqr(angle) * 0.1
    rng = np.random.default_rng(1)
    # The node's third output is an inequality row, |sin(a) w²| <= 5.
    bound = np.concatenate([np.where(order % 3 == 2, 5.0, 0.0), [0.0, 0.0]])
    return NLP(x=x, f=f, g=g, lbx=-10 * np.ones(x.numel()), ubx=10 * np.ones(x.numel()),
               x0=rng.uniform(-1, 1, x.numel()), lbg=-bound, ubg=bound,
               p=p, p_value=np.array([0.2]) if with_parameter else None, separable=rows)


@pytest.mark.parametrize(("with_parameter", "compile"), [(True, False), (False, False),
                                                         (True, True)])
def test_node_derivatives_equal_the_flat_graphs(with_parameter, compile, tmp_path, monkeypatch):
    monkeypatch.setenv("BACKENDS_CACHE_DIR", str(tmp_path))
    if compile and compiler() is None:
        pytest.skip("no C compiler")
    nlp = _pendulum_nlp(with_parameter=with_parameter)
    ours = derivative_functions(nlp, compile=compile)
    assert len(list(tmp_path.glob("*.so"))) == (2 if compile else 0)
    reference = ca.nlpsol("reference", "ipopt", nlp.nlpsol_dict(),
                          {"ipopt": {"print_level": 0}, "print_time": False})
    rng = np.random.default_rng(2)
    x = rng.standard_normal(nlp.n)
    p = nlp.p_or_empty()
    lam_g = rng.standard_normal(nlp.m)
    for option, name, args in (("grad_f", "nlp_grad_f", (x, p)),
                               ("jac_g", "nlp_jac_g", (x, p)),
                               ("hess_lag", "nlp_hess_l", (x, p, 0.7, lam_g))):
        mine = ours[option](*args)
        theirs = reference.get_function(name)(*args)
        mine, theirs = ([mine] if not isinstance(mine, tuple) else mine,
                        [theirs] if not isinstance(theirs, tuple) else theirs)
        for a, b in zip(mine, theirs, strict=True):
            np.testing.assert_allclose(np.array(ca.densify(a)), np.array(ca.densify(b)),
                                       rtol=1e-10, atol=1e-10, err_msg=option)
    hessian = ours["hess_lag"].sparsity_out(0)
    assert hessian.is_triu()


def test_ipopt_with_node_derivatives_reaches_the_flat_solvers_optimum():
    nlp = _pendulum_nlp()
    node = IpoptBackend(tol=1e-10).solve(nlp)
    flat = IpoptBackend(tol=1e-10, separable=False).solve(nlp)
    assert node.converged and flat.converged
    np.testing.assert_allclose(node.x, flat.x, atol=1e-7)
    assert abs(node.objective - flat.objective) < 1e-9 * max(1.0, abs(flat.objective))


def test_inputs_that_are_not_affine_are_refused():
    x = ca.MX.sym("x", 4)
    z, d = ca.SX.sym("z", 2), ca.SX.sym("d", 0)
    node = ca.Function("node", [z, d], [z[0] * z[1]])
    rows = SeparableRows([NodeGroup(node, ca.reshape(x ** 2, 2, 2), np.zeros((0, 2)))])
    nlp = NLP(x=x, f=ca.sumsqr(x), g=rows.expression(), lbx=-np.ones(4), ubx=np.ones(4),
              x0=np.zeros(4), lbg=np.zeros(2), ubg=np.zeros(2), separable=rows)
    with pytest.raises(ValueError, match="affine"):
        derivative_functions(nlp)


def test_a_compiled_function_is_cached_and_falls_back_without_a_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("BACKENDS_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x", 3)
    function = ca.Function("f", [x], [ca.vertcat(ca.sin(x[0]) * x[1], x[2] ** 3)])
    if compiler() is not None:
        fast = compiled(function)
        libraries = list(tmp_path.glob("*.so"))
        assert len(libraries) == 1 and not fast.is_a("SXFunction")
        np.testing.assert_allclose(np.array(fast([0.3, 2.0, -1.5])),
                                   np.array(function([0.3, 2.0, -1.5])), rtol=1e-14)
        again = compiled(function)  # from the cache: no second library, no temporary left
        assert list(tmp_path.iterdir()) == libraries and not again.is_a("SXFunction")
    monkeypatch.setattr("backends.compiled.compiler", lambda: None)
    assert compiled(function) is function


def test_a_failed_compile_warns_and_evaluates_interpreted(tmp_path, monkeypatch):
    monkeypatch.setenv("BACKENDS_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr("backends.compiled.compiler", lambda: "false")  # exits 1
    x = ca.SX.sym("x", 2)
    function = ca.Function("g", [x], [x[0] * x[1]])
    with pytest.warns(RuntimeWarning, match="compiling g failed"):
        assert compiled(function) is function
    assert not list(tmp_path.rglob("*.so"))


def test_sqp_with_node_derivatives_reaches_the_flat_models_optimum():
    """sqp-osqp's model of an NLP with separable rows takes the node derivatives (its
    values equal the flat model's) and its solve reaches the flat model's optimum."""
    from backends import get_backend
    from backends.sqp.model import Model

    nlp = _pendulum_nlp()
    node_model = Model(nlp, "exact", True, 400, separable=True)
    flat_model = Model(nlp, "exact", True, 400)
    assert node_model.separable and not flat_model.separable
    rng = np.random.default_rng(4)
    x, lam_g = rng.uniform(-1, 1, nlp.n), rng.standard_normal(nlp.m)

    def matrix(values, indices, indptr, shape):
        return sparse.csc_matrix((values, indices, indptr), shape=shape).toarray()

    models = (node_model, flat_model)
    a, b = (m.all(x) for m in models)
    np.testing.assert_allclose(a[0], b[0], rtol=1e-12)
    np.testing.assert_allclose(a[1], b[1], atol=1e-10)
    np.testing.assert_allclose(a[2], b[2], atol=1e-12)
    ja, jb = (matrix(v[3], m.J_indices, m.J_indptr, (nlp.m, nlp.n))
              for v, m in zip((a, b), models, strict=True))
    np.testing.assert_allclose(ja, jb, atol=1e-10)
    ha, hb = (matrix(m.hess(x, lam_g), m.H_indices, m.H_indptr, (nlp.n, nlp.n))
              for m in models)
    np.testing.assert_allclose(ha, hb, atol=1e-9)
    node = get_backend("sqp-osqp").solve(nlp)
    flat = get_backend("sqp-osqp", separable=False).solve(nlp)
    assert node.converged and flat.converged, (node.message, flat.message)
    assert abs(node.objective - flat.objective) < 1e-8 * max(1.0, abs(flat.objective))
