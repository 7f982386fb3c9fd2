"""sqp-osqp specifics: agreement with IPOPT on collocation, fixed OSQP patterns, options."""

import dataclasses
import gc

import numpy as np
import osqp
import pytest

from backends import Status, get_backend
from backends import problems as P
from backends.sqp import (
    GlobalisationOptions,
    HessianOptions,
    QPOptions,
    SqpOptions,
    SqpOsqpBackend,
    TerminationOptions,
)


def _compare_cartpole(N):
    nlp = P.cartpole_swingup(N).nlp
    ref = get_backend("ipopt").solve(nlp)
    assert ref.converged, ref.message
    res = get_backend("sqp-osqp").solve(nlp)
    assert res.status is Status.CONVERGED, res.message
    assert res.objective == pytest.approx(ref.objective, rel=1e-6)
    assert res.constraint_violation <= 1e-6
    return res, ref


@pytest.mark.parametrize("N", [100, 400])
def test_cartpole_matches_ipopt(N):
    _compare_cartpole(N)


@pytest.mark.slow
def test_cartpole_1000_matches_ipopt():
    _compare_cartpole(1000)


def test_osqp_patterns_fixed_and_solver_persistent(monkeypatch):
    """One OSQP setup per QP kind per solve; every update keeps P/A value lengths."""
    setups, lengths = [], set()
    orig_setup, orig_update = osqp.OSQP.setup, osqp.OSQP.update

    def setup(self, P, q, A, l, u, **kw):  # noqa: E741
        setups.append((P.nnz, A.nnz))
        self._pinid_nnz = (P.nnz, A.nnz)
        return orig_setup(self, P, q, A, l, u, **kw)

    def update(self, **kw):
        if "Px" in kw:
            assert kw["Px"].size == self._pinid_nnz[0]
            lengths.add(("P", kw["Px"].size))
        if "Ax" in kw:
            assert kw["Ax"].size == self._pinid_nnz[1]
            lengths.add(("A", kw["Ax"].size))
        return orig_update(self, **kw)

    monkeypatch.setattr(osqp.OSQP, "setup", setup)
    monkeypatch.setattr(osqp.OSQP, "update", update)
    # (OSQP alone: with the direct solve the cart-pole needs no OSQP iteration)
    res = get_backend("sqp-osqp", direct_qp=False).solve(P.cartpole_swingup(60).nlp)
    assert res.converged, res.message
    assert 1 <= len(setups) <= 2  # plain QP (+ elastic normal-step QP if needed)
    assert res.iterations > len(setups)
    assert {k for k, _ in lengths} == {"P", "A"}


def test_model_cache_per_backend_and_nlp():
    """Each backend keeps the models of the NLPs it solved (built once, reused), apart from
    other backends; a cached model gives the same iterates; an entry goes with its NLP."""
    nlp = P.hs071().nlp
    first, other = get_backend("sqp-osqp"), get_backend("sqp-osqp")
    res1 = first.solve(nlp)
    (model,) = first.model_cache.models(nlp).values()
    res2 = first.solve(nlp)
    (again,) = first.model_cache.models(nlp).values()
    assert again is model  # reused, not rebuilt
    assert other.model_cache.models(nlp) == {}
    res3 = other.solve(nlp)
    (own,) = other.model_cache.models(nlp).values()
    assert own is not model
    for res in (res2, res3):
        assert res.iterations == res1.iterations
        np.testing.assert_array_equal(res.x, res1.x)
    SqpOsqpBackend(hessian="auto").solve(nlp)  # another instance's options: not in these
    assert len(first.model_cache.models(nlp)) == 1
    del nlp, model, again, own
    gc.collect()
    assert len(first.model_cache) == 0 and len(other.model_cache) == 0


def test_gauss_newton_option():
    tp = P.rosenbrock()
    res = get_backend("sqp-osqp", hessian="gauss-newton").solve(tp.nlp)
    assert res.converged, res.message
    np.testing.assert_allclose(res.x, tp.x_star, atol=1e-6)
    res = get_backend("sqp-osqp", hessian="auto").solve(tp.nlp)
    assert res.converged


def test_gauss_newton_needs_residuals():
    with pytest.raises(ValueError, match="residuals"):
        get_backend("sqp-osqp", hessian="gauss-newton").solve(P.hs071().nlp)


@pytest.mark.parametrize("convexify", ["finsler", "abs", "clip"])
def test_convexification_modes(convexify):
    res = get_backend("sqp-osqp", convexify=convexify).solve(P.hs071().nlp)
    assert res.converged, res.message
    assert res.objective == pytest.approx(17.0140172891563, rel=1e-7)


def test_options_flat_and_grouped():
    """Flat keywords land in their group; the same options given grouped are equal."""
    from pinid.benchmark import SQP_OPTIONS

    flat = SqpOsqpBackend(max_iter=7.0, hessian="gn-exact", armijo=1e-3, osqp={"rho": 0.2})
    opts = flat.options
    assert opts.termination.max_iter == 7 and isinstance(opts.termination.max_iter, int)
    assert opts.hessian.hessian == "gn-exact" and opts.globalisation.armijo == 1e-3
    assert opts.qp.osqp_settings["rho"] == 0.2
    assert opts.qp.osqp_settings["max_iter"] == opts.qp.qp_max_iter == 4000
    grouped = SqpOptions(termination=TerminationOptions(max_iter=7),
                         hessian=HessianOptions(hessian="gn-exact"),
                         globalisation=GlobalisationOptions(armijo=1e-3),
                         qp=QPOptions(osqp={"rho": 0.2}))
    assert SqpOsqpBackend(grouped).options == opts
    assert SqpOsqpBackend(grouped, max_iter=9).options.termination.max_iter == 9
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.termination.tol = 1.0
    with pytest.raises(TypeError, match="armijoo"):
        SqpOsqpBackend(armijoo=1e-3)
    assert SqpOsqpBackend(**SQP_OPTIONS).options.qp.polish_below == SQP_OPTIONS["polish_below"]


def test_bad_options():
    with pytest.raises(ValueError):
        SqpOsqpBackend(hessian="bfgs")
    with pytest.raises(ValueError):
        SqpOsqpBackend(convexify="magic")
    with pytest.raises(ValueError, match="dual_step"):
        SqpOsqpBackend(dual_step="half")


def test_qp_iteration_limit_is_not_infeasible():
    res = get_backend("sqp-osqp", qp_max_iter=1).solve(P.hs071().nlp)
    assert res.status is not Status.INFEASIBLE
    assert res.status is not Status.CONVERGED or res.iterations > 0


def test_verbose_log(capsys):
    res = get_backend("sqp-osqp", verbose=True).solve(P.hs035().nlp)
    out = capsys.readouterr().out
    assert "iter" in out and "objective" in out and "qp_it" in out
    assert res.stats["log"] and {"iter", "objective", "inf_pr", "inf_du", "alpha",
                                 "qp_iters", "qp_time"} <= set(res.stats["log"][0])


def test_tolerances_passable():
    loose = get_backend("sqp-osqp", tol=1e-3).solve(P.hs071().nlp)
    tight = get_backend("sqp-osqp", tol=1e-10).solve(P.hs071().nlp)
    assert loose.converged and tight.converged
    assert loose.iterations <= tight.iterations


def test_filter_rejects_dominated_points_and_large_violations():
    from backends.sqp.globalisation import Filter

    flt = Filter(GlobalisationOptions(), theta0=0.0)  # theta_max = 1 x max(1, 0)
    assert flt.acceptable(0.5, 10.0)
    assert not flt.acceptable(1.5, -1e9)  # above theta_max, however low f
    flt.add(0.5, 2.0)
    assert not flt.acceptable(0.6, 2.5)  # dominated: more violation and higher f
    assert flt.acceptable(0.6, 1.0) and flt.acceptable(0.1, 5.0)
    flt.add(0.1, 1.0)  # dominates (0.5, 2.0): that entry goes
    assert len(flt.entries) == 1


def test_filter_and_merit_reach_the_same_optimum():
    nlp = P.cartpole_swingup(100).nlp
    filt = get_backend("sqp-osqp").solve(nlp)
    merit = get_backend("sqp-osqp", line_search="merit").solve(nlp)
    assert filt.converged and merit.converged, (filt.message, merit.message)
    assert filt.objective == pytest.approx(merit.objective, rel=1e-8)
    with pytest.raises(ValueError, match="line_search"):
        SqpOsqpBackend(line_search="trust")


def test_direct_solve_takes_inequality_rows():
    """An NLP with inequality rows: the QPs are solved by the direct KKT solve with the
    inequality rows in its active set, to the same optimum as OSQP alone and IPOPT."""
    import casadi as ca

    from backends import NLP

    x = ca.SX.sym("x", 3)
    nlp = NLP(x=x, f=(x[0] - 2) ** 2 + (x[1] - 1) ** 2 + x[2] ** 2,
              g=ca.vertcat(x[0] + x[1] + x[2] - 1, x[0] ** 2 + x[1] ** 2),
              lbg=np.array([0.0, -np.inf]), ubg=np.array([0.0, 1.0]),
              lbx=np.full(3, -5.0), ubx=np.full(3, 5.0), x0=np.array([0.5, 0.5, 0.0]))
    ref = get_backend("ipopt").solve(nlp)
    direct = get_backend("sqp-osqp").solve(nlp)
    plain = get_backend("sqp-osqp", direct_inequalities=False).solve(nlp)
    assert direct.converged and plain.converged
    assert direct.stats["profile"]["direct_steps"] == direct.iterations
    assert plain.stats["profile"]["direct_steps"] == 0
    np.testing.assert_allclose(direct.x, ref.x, atol=1e-6)
    np.testing.assert_allclose(plain.x, ref.x, atol=1e-5)
    assert direct.lam_g[1] > 0.1  # the inequality is active at the optimum


def test_infeasible_linearisations_solved_directly():
    """The cart-pole's first linearisations are infeasible (the bounds and the linearised
    defects admit no step): the composite step's normal and relaxed QPs go through the
    direct solve, no OSQP iteration, to IPOPT's optimum; without them OSQP solves the same."""
    nlp = P.cartpole_swingup(400).nlp
    ref = get_backend("ipopt").solve(nlp)
    res = get_backend("sqp-osqp").solve(nlp)
    osqp_only = get_backend("sqp-osqp", direct_relaxed_max_tries=0).solve(nlp)
    assert res.converged and osqp_only.converged, (res.message, osqp_only.message)
    kinds = [(kind, status) for e in res.stats["log"] for kind, status, _ in e["trace"]]
    assert ("normal-direct", "solved") in kinds and ("relaxed-direct", "solved") in kinds
    # (the active-set iteration of a normal step can cycle; that step then goes to OSQP)
    assert res.stats["profile"]["qp_iters"] < 0.25 * osqp_only.stats["profile"]["qp_iters"]
    for r in (res, osqp_only):
        assert r.objective == pytest.approx(ref.objective, rel=1e-6)


def test_least_squares_step_matches_lsq_linear():
    """DirectKKT.least_squares_step: min 1/2 rho |d|^2 + 1/2 |J d - b|^2 on the bounds, as
    scipy's bounded least squares finds it, with its slack b - J d."""
    import scipy.sparse as sp
    from scipy.optimize import lsq_linear

    from backends.sqp.model import Model

    rho = 1e-4
    for N in (20, 100):
        nlp = P.cartpole_swingup(N).nlp
        model = Model(nlp, "exact", True, 400)
        x = nlp.x0
        _, _, g, jnz = model.all(x)
        J = sp.csc_matrix((jnz, model.J_indices, model.J_indptr), shape=(model.m, model.n))
        b, lo, hi = nlp.lbg - g, nlp.lbx - x, nlp.ubx - x
        res, info = model.kkt().least_squares_step(jnz, b, lo, hi, rho,
                                                   np.zeros(model.n, dtype=np.int8))
        assert res is not None, info
        free = lo < hi
        A = np.vstack([J[:, free].toarray(), np.sqrt(rho) * np.eye(int(free.sum()))])
        rhs = np.concatenate([b - J[:, ~free] @ lo[~free], np.zeros(int(free.sum()))])
        ref = lsq_linear(A, rhs, bounds=(lo[free], hi[free]), tol=1e-13, method="bvls")
        cost = 0.5 * float(res.slack @ res.slack) + 0.5 * rho * float(res.d[free] @ res.d[free])
        assert cost == pytest.approx(ref.cost, rel=1e-8)
        np.testing.assert_allclose(res.d[free], ref.x, atol=1e-6)
        np.testing.assert_allclose(res.slack, b - J @ res.d, atol=1e-12)


def test_converged_only_at_tol_unless_the_acceptable_level_is_asked_for():
    """By default "converged" means the scaled KKT error reached tol: with an unreachable
    tol the solve ends at its iteration limit; with acceptable_iter > 0 it stops at the
    acceptable level and says so."""
    nlp = P.hs071().nlp
    strict = get_backend("sqp-osqp", tol=0.0, max_iter=40).solve(nlp)
    assert strict.status is Status.ITERATION_LIMIT, strict.message
    loose = get_backend("sqp-osqp", tol=0.0, max_iter=40, acceptable_iter=3).solve(nlp)
    assert loose.status is Status.CONVERGED and "acceptable level only" in loose.message
    assert loose.iterations < strict.iterations


def _box_qp_kkt(H: np.ndarray, delta_min: float):
    """DirectKKT on min 1/2 d'Hd + g'd, -1 <= d <= 1, with one free row (sum d)."""
    import types

    import scipy.sparse as sp

    from backends.sqp.kkt import DirectKKT

    Hu = sp.csc_matrix(np.triu(H))
    Jc = sp.csc_matrix(np.ones((1, H.shape[0])))
    model = types.SimpleNamespace(n=H.shape[0], m=1, H_indices=Hu.indices,
                                  H_indptr=Hu.indptr, J_indices=Jc.indices,
                                  J_indptr=Jc.indptr, fun_gn=None)
    kkt = DirectKKT(model)
    kkt.delta_min = delta_min
    return kkt, Hu.data, Jc.data


def _assert_box_qp_optimal(H, g, d, tol=1e-9):
    """KKT of the box QP checked independently: feasible, and the gradient's sign fits the
    active side (zero where free)."""
    grad = H @ d + g
    assert np.all(np.abs(d) <= 1 + tol)
    free = np.abs(d) < 1 - 1e-7
    np.testing.assert_allclose(grad[free], 0.0, atol=tol * max(1.0, np.abs(g).max()))
    assert np.all(grad[d <= -1 + 1e-7] >= -tol) and np.all(grad[d >= 1 - 1e-7] <= tol)


def test_direct_active_set_does_not_cycle(monkeypatch):
    """The block primal-dual active-set corrections cycle on some small convex box QPs
    (3-6 variables, random SPD Hessians); after the first repeated active set the solve
    changes one constraint at a time (least index) and reaches the optimum."""
    from backends.sqp import kkt as kkt_module

    rng = np.random.default_rng(0)
    no_bounds = (np.array([-np.inf]), np.array([np.inf]))
    qps = []
    for _ in range(300):
        n = int(rng.integers(3, 7))
        A = rng.normal(size=(n, n))
        qps.append((A @ A.T + 0.05 * np.eye(n), 3.0 * rng.normal(size=n)))

    def solve(H, g):
        n = g.size
        kkt, hnz, jnz = _box_qp_kkt(H, 1e-12)
        return kkt.solve(hnz, False, g, jnz, *no_bounds, -np.ones(n), np.ones(n),
                         np.zeros(n, np.int8), np.zeros(1, np.int8), max_tries=30)

    for H, g in qps:
        res, _, info = solve(H, g)
        assert res is not None, info
        _assert_box_qp_optimal(H, g, res.d)
    monkeypatch.setattr(kkt_module, "_least_index_change", lambda changes: changes)
    cycled = sum(solve(H, g)[0] is None for H, g in qps)
    assert cycled >= 5  # (the plain block rule: these QPs are cases that need the rule)


def test_direct_active_set_damps_a_step_that_hits_most_bounds():
    """A correction that adds more than 5 % of the variables at once (here all 200: the
    Hessian's curvature is 1e-8) restarts the active set with delta x10, twice (when so
    set); the answer is the exact solution of the QP with H + delta I (delta as returned)."""
    n = 200
    H = 1e-8 * np.eye(n)
    g = np.random.default_rng(3).normal(size=n)
    kkt, hnz, jnz = _box_qp_kkt(H, 1e-9)
    kkt.damped_restarts = 2
    res, delta, info = kkt.solve(hnz, False, g, jnz, np.array([-np.inf]), np.array([np.inf]),
                                 -np.ones(n), np.ones(n), np.zeros(n, np.int8),
                                 np.zeros(1, np.int8), max_tries=10)
    assert res is not None, info
    assert "damped restarts 2" in info and delta == pytest.approx(1e-2)
    _assert_box_qp_optimal(H + delta * np.eye(n), g, res.d)
    assert kkt.n_fact <= 6


def test_direct_solve_damps_a_stalled_refinement(monkeypatch):
    """When iterative refinement stalls above the stationarity tolerance on a right active
    set (simulated: the solve perturbed while delta < 1e-4), the same active set is solved
    again with delta x100 (at least 1e-4); the answer is the exact solution of the QP with
    H + delta I. Without damped restarts the solve gives up ("residual")."""
    from backends.sqp.kkt import DirectKKT

    n = 6
    rng = np.random.default_rng(5)
    A = rng.normal(size=(n, n))
    H = A @ A.T + 0.1 * np.eye(n)
    g = 0.01 * rng.normal(size=n)  # an interior optimum: no bound active
    refined = DirectKKT._refined_solve

    def stalled(self, Kx, lu, rhs, eps, row_on, refine, tol):
        z = refined(self, Kx, lu, rhs, eps, row_on, refine, tol)
        delta = Kx[self.pos_diag[0]] - H[0, 0]
        return z + (1e-6 if delta < 5e-5 else 0.0)

    monkeypatch.setattr(DirectKKT, "_refined_solve", stalled)
    no_bounds = (np.array([-np.inf]), np.array([np.inf]))
    for restarts, expect in ((0, False), (2, True)):
        kkt, hnz, jnz = _box_qp_kkt(H, 1e-9)
        kkt.damped_restarts = restarts
        res, delta, info = kkt.solve(hnz, False, g, jnz, *no_bounds, -np.ones(n), np.ones(n),
                                     np.zeros(n, np.int8), np.zeros(1, np.int8))
        if not expect:
            assert res is None and info.startswith("residual"), info
            continue
        assert res is not None, info
        assert delta == pytest.approx(1e-4) and "damped restarts 1" in info
        np.testing.assert_allclose((H + delta * np.eye(n)) @ res.d + g, 0.0, atol=1e-12)


def test_qp_iteration_limit_retried_cold(monkeypatch):
    """A QP stopped by OSQP's iteration limit is retried with 10x the iterations from x = y
    = 0 and OSQP's first rho, not from the stalled iterate."""
    from backends.sqp.qp import OsqpQP

    calls, resets = [], []
    solve, reset = OsqpQP.solve, OsqpQP.reset_rho

    def recording_solve(self, Px, jnz, q, lo_g, up_g, lo_x, up_x, nu, ws_x, ws_y, upd):
        res, v, y = solve(self, Px, jnz, q, lo_g, up_g, lo_x, up_x, nu, ws_x, ws_y, upd)
        calls.append((upd.get("max_iter"), ws_x, ws_y, res.status))
        return res, v, y

    monkeypatch.setattr(OsqpQP, "solve", recording_solve)
    monkeypatch.setattr(OsqpQP, "reset_rho", lambda self: (resets.append(1), reset(self)))
    res = get_backend("sqp-osqp", qp_max_iter=2, direct_qp=False).solve(P.hs035().nlp)
    retries = [i for i, c in enumerate(calls) if c[0] == 20]
    assert retries and resets, calls[:3]
    first = retries[0]
    assert "maximum iter" in calls[first - 1][3]
    _, ws_x, ws_y, _ = calls[first]
    assert not np.any(ws_x) and not np.any(ws_y)
    assert res.status is not Status.INFEASIBLE


def test_schur_update_solves_and_counts_inertia_as_a_factorisation():
    """_SchurSolve: K0 (a regularised KKT matrix, factorised by QDLDL) with the rows and
    columns of a few indices replaced; its solves match a dense solve of K1 and its
    inertia test agrees with K1's eigenvalues, including changes that make K1 indefinite
    in the wrong way."""
    import qdldl
    import scipy.sparse as sp

    from backends.sqp.kkt import _SchurSolve

    rng = np.random.default_rng(11)
    agree = {True: 0, False: 0}
    for _ in range(60):
        n, m = 12, 5
        A = rng.normal(size=(n, n))
        H = A @ A.T / n + 0.5 * np.eye(n)
        J = rng.normal(size=(m, n))
        K0 = np.block([[H, J.T], [J, -1e-2 * np.eye(m)]])
        lu = qdldl.Solver(sp.csc_matrix(np.triu(K0)), upper=True)
        c = int(rng.integers(1, 5))
        C = np.sort(rng.choice(n + m, size=c, replace=False))
        K1 = K0.copy()
        R = rng.normal(size=(n + m, c)) * (rng.random((n + m, c)) < 0.5)
        R[C, :] = 0.5 * (R[C, :] + R[C, :].T)
        # rows/columns C: new values (a diagonal of either sign, so some K1 lose the inertia)
        R[C, np.arange(c)] = rng.choice([-1.0, 1.0], size=c) * rng.uniform(0.1, 3.0, size=c)
        K1[:, C] = R
        K1[C, :] = R.T
        columns = []
        for i in C:
            col = K1[:, i].copy()
            col[i] = 0.0
            e = np.zeros(n + m)
            e[i] = 1.0
            columns.append((lu.solve(e), col, lu.solve(col) if np.any(col) else None))
        schur = _SchurSolve(lu, C, columns, K1[np.ix_(C, C)])
        lam = np.linalg.eigvalsh(K1)
        right = bool(np.count_nonzero(lam > 0) == n and np.count_nonzero(lam < 0) == m)
        if schur.inertia is None:
            assert np.abs(lam).min() < 1e-3  # (only a nearly singular K1 is left in doubt)
            continue
        assert schur.inertia == right
        agree[right] += 1
        r = rng.normal(size=n + m)
        np.testing.assert_allclose(schur.solve(r), np.linalg.solve(K1, r),
                                   rtol=1e-8, atol=1e-8 * np.abs(np.linalg.solve(K1, r)).max())
    assert agree[True] >= 10 and agree[False] >= 10  # (both answers were tested)


def test_direct_solve_with_schur_updates_matches_refactorising():
    """DirectKKT.solve with Schur-complement updates of its active-set corrections: the
    same answers as refactorising every correction, on the box QPs of the cycling test,
    with fewer factorisations."""
    no_bounds = (np.array([-np.inf]), np.array([np.inf]))
    counts = {}
    answers = {}
    for cap in (0, 16):
        rng = np.random.default_rng(0)
        facts = updates = 0
        answers[cap] = []
        for _ in range(150):
            n = int(rng.integers(8, 20))
            A = rng.normal(size=(n, n))
            H, g = A @ A.T + 0.05 * np.eye(n), 3.0 * rng.normal(size=n)
            kkt, hnz, jnz = _box_qp_kkt(H, 1e-12)
            kkt.update_max_solves = cap
            res, _, info = kkt.solve(hnz, False, g, jnz, *no_bounds, -np.ones(n), np.ones(n),
                                     np.zeros(n, np.int8), np.zeros(1, np.int8), max_tries=30)
            assert res is not None, info
            _assert_box_qp_optimal(H, g, res.d)
            answers[cap].append(res.d)
            facts += kkt.n_fact
            updates += kkt.n_update
        counts[cap] = (facts, updates)
    for a, b in zip(answers[0], answers[16], strict=True):
        np.testing.assert_allclose(a, b, atol=1e-9)
    assert counts[0][1] == 0 and counts[16][1] > 100
    assert counts[16][0] < 0.6 * counts[0][0], counts
