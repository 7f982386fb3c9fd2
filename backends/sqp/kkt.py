"""Direct KKT solves: the QP restricted to a guessed active set (an acceleration of the
OSQP path), and the least-squares normal step of an equality-constrained NLP."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import qdldl
import scipy.sparse as sp

from .qpresult import QPResult
from .sparsity import csc_entries, union_pattern

__all__ = ["DirectKKT"]


class DirectKKT:
    """Equality-constrained QP on a guessed active set, solved exactly by one sparse LDL' of
    the KKT matrix (QDLDL, fixed order, no pivoting, iterative refinement); an
    acceleration of the OSQP path, used only when its answer passes the QP's own KKT test
    (stationarity, feasibility of every bound and inequality, multiplier signs) and the
    inertia (signs of the pivots) shows the reduced Hessian positive definite.  An active
    set a few indices away from the last factorised one is solved through that
    factorisation and a small Schur complement instead of a new one (:class:`_SchurSolve`).

        [ H + delta I   J_a' ] [ d ]   [ -grad f ]
        [ J_a        -eps I  ] [ y ] = [  b_a    ]

    Variables on an active bound (fixed ones included) are eliminated (unit row, d_i =
    target); inactive inequality rows get a unit (-1) diagonal and y_j = 0, so the pattern
    and the expected inertia (n positive, m negative eigenvalues) never change.  delta is
    IPOPT's inertia correction (grows x8 from the last value / 3 until the inertia is right).
    """

    def __init__(self, model):
        n, m = model.n, model.m
        self.model = model
        self.n, self.m = n, m
        N = n + m
        hr = model.H_indices
        hc = np.repeat(np.arange(n), np.diff(model.H_indptr))
        jr = model.J_indices
        jc = np.repeat(np.arange(n), np.diff(model.J_indptr))
        self.h_r, self.h_c = hr, hc
        self.j_r, self.j_c = jr, jc
        self.g_r = self.g_c = None
        if model.fun_gn is not None:
            self.g_r, self.g_c = csc_entries(model.fun_gn.sparsity_out(0))
        off = hr != hc
        rows = [hr, hc[off], np.arange(N), n + jr, jc]
        cols = [hc, hr[off], np.arange(N), jc, n + jr]
        if self.g_r is not None:
            goff = self.g_r != self.g_c
            rows += [self.g_r, self.g_c[goff]]
            cols += [self.g_c, self.g_r[goff]]
        self.indptr, self.indices, pos = union_pattern(rows, cols, N)
        self.nnz = self.indices.size

        self.pos_h = pos(hr, hc)
        self.pos_ht = pos(hc[off], hr[off])
        self.h_off = off
        self.pos_diag = pos(np.arange(N), np.arange(N))
        self.pos_j = pos(n + jr, jc)
        self.pos_jt = pos(jc, n + jr)
        if self.g_r is not None:
            self.pos_g = pos(self.g_r, self.g_c)
            self.pos_gt = pos(self.g_c[goff], self.g_r[goff])
            self.g_off = goff
        # the upper triangle (QDLDL's input), in the same CSC order as the full pattern
        cols = np.repeat(np.arange(N), np.diff(self.indptr))
        self.upper = self.indices <= cols
        self.up_indices = self.indices[self.upper]
        self.up_indptr = np.concatenate([[0], np.cumsum(np.bincount(
            cols[self.upper], minlength=N))]).astype(self.indptr.dtype)
        self.ldl = None  # qdldl.Solver: AMD order and symbolic factorisation once
        self.delta_last = 0.0
        self.delta_min = 1e-20  # smallest delta tried (the SQP sets its option)
        self.damped_restarts = 2  # (ditto)
        self.update_max_solves = 16  # (ditto; 0: always factorise)
        self.n_fact = 0
        self.n_update = 0  # active sets solved through a Schur complement
        self._key = None
        self._base: _Factorised | None = None  # the K the solver holds, for updates
        self._sym = {}  # per Hessian kind (gn): H's full CSC pattern, its upper-value sources

    def _factor(self, Kx):
        """LDL' of the symmetric K without pivoting (QDLDL, approximate-minimum-degree order
        fixed at the first factorisation, numeric refactorisations after it); the signs of
        D give the inertia (Sylvester).  Returns (solver with .solve, inertia ok)."""
        N = self.n + self.m
        self._key = None  # the factorisation any cached key refers to is overwritten
        self._base = None
        Ku = sp.csc_matrix((Kx[self.upper], self.up_indices, self.up_indptr), shape=(N, N))
        self.n_fact += 1
        try:
            if self.ldl is None:
                self.ldl = qdldl.Solver(Ku, upper=True)
            else:
                self.ldl.update(Ku, upper=True)
        except RuntimeError:  # a zero pivot in the first factorisation
            self.ldl = None
            return None, False
        d = self.ldl.factors()[1]  # (a zero pivot in an update leaves zeros in d)
        good = bool(np.isfinite(d).all() and np.count_nonzero(d < 0) == self.m
                    and np.count_nonzero(d == 0) == 0)
        return self.ldl, good

    def _hessian(self, hnz, gn: bool):
        """(rows, cols, values, full-pattern positions, mirrored positions/mask)."""
        if gn:
            return self.g_r, self.g_c, hnz, self.pos_g, self.pos_gt, self.g_off
        return self.h_r, self.h_c, hnz, self.pos_h, self.pos_ht, self.h_off

    def _matrix(self, hnz, gn, jnz, delta, eps, elim, row_on):
        n = self.n
        hr, hc, hv, ph, pht, hoff = self._hessian(hnz, gn)
        keep = ~(elim[hr] | elim[hc])
        hv = np.where(keep, hv, 0.0)
        dg = np.empty(n + self.m)
        dg[:n] = np.where(elim, 1.0, delta)
        dg[n:] = np.where(row_on, -eps, -1.0)
        jv = np.where(~elim[self.j_c] & row_on[self.j_r], jnz, 0.0)
        pos = np.concatenate([ph, pht, self.pos_diag, self.pos_j, self.pos_jt])
        val = np.concatenate([hv, hv[hoff], dg, jv, jv])
        return np.bincount(pos, weights=val, minlength=self.nnz)

    def hessian(self, hnz, gn) -> sp.csc_matrix:
        """H (n x n, both triangles) from its upper-triangle values."""
        if gn not in self._sym:
            hr, hc, *_ = self._hessian(hnz, gn)
            off = hr != hc
            indptr, indices, pos = union_pattern([hr, hc[off]], [hc, hr[off]], self.n)
            src = np.empty(indices.size, dtype=np.int64)
            src[pos(hr, hc)] = np.arange(hr.size)
            src[pos(hc[off], hr[off])] = np.flatnonzero(off)
            self._sym[gn] = (indptr, indices, src)
        indptr, indices, src = self._sym[gn]
        return sp.csc_matrix((hnz[src], indices, indptr), shape=(self.n, self.n))

    def _factor_corrected(self, hnz, gn, jnz, delta, eps, elim, row_on,
                          max_delta_trials, delta_max):
        """Factorise K with IPOPT's inertia correction: delta grows until the inertia is
        right.  Returns (Kx, lu, delta), lu None if no delta <= delta_max works."""
        if delta == 0.0 and self.delta_last > 0.0:
            # IPOPT tries delta = 0 first; here the last correction was needed
            delta = self.delta_last / 3.0
        # never below delta_min: at delta = 0 a zero-curvature variable gives a zero pivot
        # and the factorisation fails (with SuperLU, which pivoted off the diagonal there:
        # 6.5 s and 75x the fill on the 1,000-node cart-pole)
        delta = max(delta, self.delta_min)
        fresh = self.delta_last == 0.0
        for k in range(max_delta_trials):
            key = (delta, elim.tobytes(), row_on.tobytes())
            c = self._key
            if c is not None and c[0] is hnz and c[1] is jnz and c[2] == key:
                return c[3], c[4], delta  # factorised already (SOC)
            Kx = self._matrix(hnz, gn, jnz, delta, eps, elim, row_on)
            lu, good = self._updated(Kx, hnz, jnz, delta, eps, elim, row_on)
            if lu is None:
                lu, good = self._factor(Kx)
                if good:
                    self._base = _Factorised(hnz, jnz, delta, eps, elim.copy(), row_on.copy())
            self._key = (hnz, jnz, key, Kx, lu) if good else None
            if good:
                return Kx, lu, delta
            if k == 0 and fresh:
                delta = max(delta, 1e-4)  # IPOPT's first correction
            else:
                delta *= 100.0 if fresh and k == 1 else 8.0
            if delta > delta_max:
                break
        return None, None, delta

    def _updated(self, Kx, hnz, jnz, delta, eps, elim, row_on):
        """K (values Kx) through the last factorisation when K differs from it only in the
        rows and columns of a few variables (bound made active or inactive) and rows (made
        active or inactive), with the same Hessian, Jacobian, delta and eps.  Returns
        (solver, inertia ok), or (None, False) when a factorisation is cheaper (more than
        ``update_max_solves`` solves with the factorisation since it was made) or the
        inertia is in doubt."""
        base = self._base
        if (base is None or self.update_max_solves <= 0 or base.hnz is not hnz
                or base.jnz is not jnz or base.delta != delta or base.eps != eps):
            return None, False
        changed = np.concatenate([np.flatnonzero(elim != base.elim),
                                  self.n + np.flatnonzero(row_on != base.row_on)])
        if changed.size == 0 or changed.size > self.update_max_solves:
            return None, False
        N = self.n + self.m
        K = sp.csc_matrix((Kx, self.indices, self.indptr), shape=(N, N))
        cache = base.columns
        if not set(changed.tolist()).issuperset(cache):
            cache.clear()  # an index changed back: the columns hold its changed state
        new = [i for i in changed.tolist() if i not in cache]
        cols = K[:, new].toarray()
        cols[new, np.arange(len(new))] = 0.0
        coupled = np.abs(cols).max(axis=0, initial=0.0) > 0.0
        solves = len(new) + int(coupled.sum())
        if base.solves + solves > self.update_max_solves:
            return None, False
        base.solves += solves
        for k, i in enumerate(new):
            e = np.zeros(N)
            e[i] = 1.0
            col = cols[:, k].copy()
            cache[i] = (self.ldl.solve(e), col, self.ldl.solve(col) if coupled[k] else None)
        schur = _SchurSolve(self.ldl, changed, [cache[i] for i in changed.tolist()],
                            K[changed, :][:, changed].toarray())
        if schur.inertia is None:
            return None, False
        self.n_update += 1
        return schur, schur.inertia

    def _jacobian(self, jnz) -> sp.csc_matrix:
        """J (m x n) from its values in the model's pattern."""
        return sp.csc_matrix((jnz, self.model.J_indices, self.model.J_indptr),
                             shape=(self.m, self.n))

    def _refined_solve(self, Kx, lu, rhs, eps, row_on, refine, tol):
        """K z = rhs with the eps-free K by iterative refinement on the LDL' of K."""
        n, m = self.n, self.m
        K = sp.csc_matrix((Kx, self.indices, self.indptr), shape=(n + m, n + m))
        eps_rows = np.concatenate([np.zeros(n), np.where(row_on, eps, 0.0)])
        z = lu.solve(rhs)
        best, best_z, stalls = np.inf, z, 0
        for _ in range(refine):  # (solves are cheap next to the factorisation)
            res = rhs - K @ z - eps_rows * z  # (K + eps on the active rows is eps-free)
            rn = float(np.abs(res).max(initial=0.0))
            if not np.isfinite(rn):
                break
            # progress: a fall by half below 100 tol (10x below what the QP's KKT test
            # needs), by 10 % above it; the residual need not fall at every step (a
            # nearly singular K with delta ~ eps), so two steps in a row without progress
            # end it, and the best z is kept
            if rn < (0.5 if rn <= 100.0 * tol else 0.9) * best:
                stalls = 0
            else:
                stalls += 1
            if rn < best:
                best, best_z = rn, z
            if rn <= tol or stalls >= 2:
                break
            z = z + lu.solve(res)
        return best_z

    def solve(self, hnz, gn, gf, jnz, lo_g, up_g, lo_x, up_x, act_x, act_g, *,
              max_tries=4, max_delta_trials=12, delta_max=1e10, refine=50, rtol=1e-9,
              delta0=0.0, mult_max=1e8, blowup_fraction=0.05):
        """act_x / act_g: -1 lower active, +1 upper active, 0 inactive (equalities and fixed
        variables are always active).  Returns (QPResult or None, delta, info str).

        The primal-dual active-set iteration (Hintermueller, Ito & Kunisch, SIAM J. Optim.
        13, 2003) converges when the reduced Hessian is well conditioned; with a nearly
        singular one the first step is long, hits thousands of bounds at once, and the
        iteration cycles among over-determined active sets.  When one correction adds more
        than ``blowup_fraction`` of the variables, the solve restarts from the initial
        active set with delta x10 (at least 1e-3), up to ``damped_restarts`` times: the
        answer is then the exact solution of the QP with H + delta I, a proximal
        (Levenberg-Marquardt) damping of the step as in the inertia correction.  The same
        damping, on the same active set, answers a refinement that stalls above the
        stationarity tolerance (a nearly singular K)."""
        n = self.n
        bounds = _Bounds(lo_g, up_g, lo_x, up_x)
        act_x, act_g = bounds.initial_active_set(act_x, act_g)
        act_x0, act_g0 = act_x.copy(), act_g.copy()
        restarts = 0
        seen: set[bytes] = set()
        single = False  # one change per correction (Murty's least-index rule) once cycling
        blowup = max(50, int(blowup_fraction * n))
        gscale = max(1.0, float(np.abs(gf).max(initial=0.0)))
        bscale = max(1.0, float(np.abs(np.concatenate(
            [lo_g[bounds.eq_g], lo_x[bounds.fix_x]])).max(initial=0.0)))
        ftol, dtol = rtol * bscale * 10, rtol * gscale * 10
        system = _KKTSystem(self._jacobian(jnz), self.hessian(hnz, gn), hnz, gn, gf, jnz,
                            bounds)
        t0 = time.perf_counter()
        info = ""
        delta = float(delta0)
        tries, budget = 0, max_tries
        while tries < budget:
            tries += 1
            step, delta = self._active_set_step(
                system, act_x, act_g, delta, max_delta_trials, delta_max, refine,
                1e-1 * rtol * min(gscale, bscale), ftol, dtol)
            if isinstance(step, str):
                return None, delta, step
            drop_x, drop_g, add_lo, add_up, gadd_lo, gadd_up = step.changes
            n_changes = int((drop_x | add_lo | add_up).sum() + (drop_g | gadd_lo | gadd_up).sum())
            info = (f"try {tries - 1}: stat {step.stat:.1e} feas {step.feas:.1e} "
                    f"delta {delta:.1e} changes {n_changes}"
                    + (f" damped restarts {restarts}" if restarts else ""))
            if n_changes == 0:
                if step.stat > dtol or step.feas > ftol:
                    if restarts < self.damped_restarts:
                        # refinement stalled on a nearly singular K: the same active set
                        # with delta x100 (at least 1e-4), a better conditioned K
                        restarts += 1
                        delta = max(100.0 * delta, 1e-4)
                        budget += 1
                        continue
                    return None, delta, "residual " + info
                answer = _answer(step, act_x, act_g, mult_max * gscale, t0)
                if isinstance(answer, str):
                    return None, delta, answer + info
                return answer, delta, info
            n_adds = int((add_lo | add_up).sum() + (gadd_lo | gadd_up).sum())
            if n_adds > blowup and restarts < self.damped_restarts:
                restarts += 1
                delta = max(10.0 * delta, 1e-3)
                act_x, act_g = act_x0.copy(), act_g0.copy()
                budget = tries + max_tries  # (a fresh budget of corrections)
                seen.clear()
                single = False
                continue
            changes = _least_index_change(step.changes) if single else step.changes
            _apply_corrections(act_x, act_g, changes)
            key = act_x.tobytes() + act_g.tobytes()
            if key in seen and not single:
                # the block corrections cycle: from here one change at a time, which
                # terminates for a positive definite reduced Hessian (Murty, 1974)
                single = True
                budget = tries + 2 * max_tries - 1  # (about twice the budget for them)
            seen.add(key)
        return None, delta, "active set " + info

    def _active_set_step(self, system: _KKTSystem, act_x, act_g, delta: float,
                         max_delta_trials: int, delta_max: float, refine: int,
                         refine_tol: float, ftol: float, dtol: float
                         ) -> tuple[_Step | str, float]:
        """The QP on one active set: factorise its KKT matrix (inertia-corrected from
        ``delta``), solve it with iterative refinement (eps -> 0) and test the QP's KKT
        conditions.  Returns (the step, or why there is none; delta)."""
        n, eps = self.n, 1e-9
        H, J, gf, bounds = system.H, system.J, system.gf, system.bounds
        lo_g, up_g, lo_x, up_x = bounds.lo_g, bounds.up_g, bounds.lo_x, bounds.up_x
        elim = act_x != 0
        row_on = act_g != 0
        t = np.where(act_x < 0, lo_x, np.where(act_x > 0, up_x, 0.0))
        t = np.where(elim, t, 0.0)
        b = np.where(act_g < 0, lo_g, np.where(act_g > 0, up_g, 0.0))
        Kx, lu, delta = self._factor_corrected(system.hnz, system.gn, system.jnz, delta, eps,
                                               elim, row_on, max_delta_trials, delta_max)
        if lu is None:
            return "inertia", delta
        if delta > 0:
            self.delta_last = delta
        # ---- right-hand side and solve with iterative refinement (eps -> 0)
        rx = -gf - (H @ t + delta * t)
        rx[elim] = t[elim]
        rg = b - J @ t
        rg[~row_on] = 0.0
        z = self._refined_solve(Kx, lu, np.concatenate([rx, rg]), eps, row_on, refine,
                                refine_tol)
        d = z[:n]
        y_g = np.where(row_on, z[n:], 0.0)
        if not np.isfinite(z).all():
            return "nan", delta
        # ---- the QP's KKT conditions (un-eliminated, no eps)
        grad = gf + H @ d + delta * d + J.T @ y_g
        y_x = np.where(elim, -grad, 0.0)
        stat = float(np.abs(grad[~elim]).max(initial=0.0))
        jd = J @ d
        changes = bounds.corrections(act_x, act_g, d, jd, y_x, y_g, ftol, dtol)
        feas = max(float(np.abs(jd - b)[row_on].max(initial=0.0)),
                   float(np.abs(d - t)[elim].max(initial=0.0)))
        return _Step(d, y_g, y_x, stat, feas, changes), delta

    def least_squares_step(self, jnz, b, lo_x, up_x, rho, act_x, *, max_tries=20,
                           refine=20, rtol=1e-9):
        """The normal step of an equality-constrained NLP's infeasible linearisation:
        min 1/2 rho ||d||^2 + 1/2 ||J d - b||^2, lo_x <= d <= up_x, by a primal-dual active
        set on the bounds.  Its KKT matrix [rho I, J'; J, -I] is quasi-definite, so it
        needs no inertia correction.  Returns (QPResult with slack = b - J d, or None;
        info str)."""
        n, m = self.n, self.m
        J = self._jacobian(jnz)
        bounds = _Bounds(b, b, lo_x, up_x)
        act_x, act_g = bounds.initial_active_set(act_x, np.zeros(m, dtype=np.int8))
        row_on = np.ones(m, dtype=bool)
        zero_h = np.zeros(self.h_r.size)
        delta = max(float(rho), self.delta_min)
        bscale = max(1.0, float(np.abs(b).max(initial=0.0)))
        t0 = time.perf_counter()
        info = ""
        for _try in range(max_tries):
            elim = act_x != 0
            t = np.where(elim, np.where(act_x < 0, lo_x, up_x), 0.0)
            Kx = self._matrix(zero_h, False, jnz, delta, 1.0, elim, row_on)
            lu, good = self._factor(Kx)
            if lu is None or not good:
                return None, "inertia (least squares)"
            rx = np.where(elim, t, -delta * t)
            # (eps = 0: the -I block is the problem's own, not a regularisation to remove)
            z = self._refined_solve(Kx, lu, np.concatenate([rx, b - J @ t]), 0.0, row_on,
                                    refine, 1e-3 * rtol * bscale)
            if not np.isfinite(z).all():
                return None, "nan (least squares)"
            d, y_g = z[:n], z[n:]
            grad = delta * d + J.T @ y_g
            y_x = np.where(elim, -grad, 0.0)
            jd = J @ d
            tol = rtol * bscale * 10
            changes = bounds.corrections(act_x, act_g, d, jd, y_x, y_g, tol, tol)
            n_changes = int(sum(int(c.sum()) for c in changes))
            info = f"least squares try {_try}: changes {n_changes}"
            if n_changes == 0:
                return QPResult(True, "direct", d, y_g, y_x, 0, time.perf_counter() - t0,
                                slack=b - jd, act_x=act_x.copy()), info
            _apply_corrections(act_x, act_g, changes)
        return None, "active set " + info


@dataclass
class _KKTSystem:
    """The QP that :meth:`DirectKKT.solve` solves on a sequence of active sets: its Jacobian
    and Hessian (matrices and nonzeros), Gauss-Newton flag, gradient and bounds."""

    J: sp.csc_matrix
    H: sp.csc_matrix
    hnz: np.ndarray
    gn: bool
    gf: np.ndarray
    jnz: np.ndarray
    bounds: _Bounds


@dataclass
class _Step:
    """The QP's step on one active set: d, the multipliers of the rows and of the bounds,
    the stationarity error and the violation of the active constraints, and the
    corrections of the active set (:meth:`_Bounds.corrections`)."""

    d: np.ndarray
    y_g: np.ndarray
    y_x: np.ndarray
    stat: float
    feas: float
    changes: tuple


def _answer(step: _Step, act_x, act_g, y_max: float, t0: float) -> QPResult | str:
    """The QP's answer from a step that needs no correction, or why not: multipliers above
    ``y_max`` (a nearly inconsistent linearisation: OSQP's infeasibility path)."""
    ymax = max(float(np.abs(step.y_g).max(initial=0.0)),
               float(np.abs(step.y_x).max(initial=0.0)))
    if ymax > y_max:
        return f"multipliers {ymax:.1e} "
    return QPResult(True, "direct", step.d, step.y_g, step.y_x, 0, time.perf_counter() - t0,
                    act_x=act_x.copy(), act_g=act_g.copy())


@dataclass
class _Factorised:
    """What the LDL' solver holds (its Hessian and Jacobian values, delta, eps, active set)
    and, per changed index of the Schur-complement updates made from it, (K0^-1 e_i, the
    index's new column with its own row zeroed, K0^-1 of that column or None when it is
    zero); ``solves``: the solves with the factorisation they cost."""

    hnz: np.ndarray
    jnz: np.ndarray
    delta: float
    eps: float
    elim: np.ndarray
    row_on: np.ndarray
    columns: dict = field(default_factory=dict)
    solves: int = 0


class _SchurSolve:
    """Solves with K1, a symmetric K0 whose rows and columns C (c indices) changed, through
    K0's factorisation: the bordered system

        [ K0   U ] [ z ]   [ r with r_C = 0 ]        U = [E_C, B],  B = K1[:, C], rows C = 0
        [ U'   D ] [ u ] = [ 0 ; r_C        ],       D = [[0, 0], [0, K1[C, C]]]

    has z_C = 0 and (z without C, u's second half) solves K1 (the Schur-complement update of
    active-set QP codes: Gill, Murray, Saunders & Wright, 1990; Bartlett & Biegler's QPSchur,
    Optim. Eng. 7, 2006).  By Haynsworth's inertia additivity K1 has K0's inertia exactly
    when S = D - U' K0^-1 U has c positive and c negative eigenvalues.  ``inertia``: that
    test's answer, None when S has an eigenvalue too small to trust its sign.

    ``columns``: per index of C, (K0^-1 e_i, K1[:, i] with row i zeroed, K0^-1 of it or
    None when it is zero)."""

    def __init__(self, lu0, C: np.ndarray, columns, K1_cc: np.ndarray):
        self.lu0, self.C = lu0, C
        c = C.size
        YE = np.column_stack([yE for yE, _, _ in columns])
        B = np.column_stack([col for _, col, _ in columns])
        YB = np.column_stack([np.zeros_like(yE) if yB is None else yB
                              for yE, _, yB in columns])
        # B's rows C zeroed: K0^-1 B = K0^-1 B_full - K0^-1 E_C B_full[C, :]
        BC = B[C, :].copy()
        B[C, :] = 0.0
        YB -= YE @ BC
        U = np.hstack([np.zeros_like(B), B])
        U[C, np.arange(c)] = 1.0
        Y = np.hstack([YE, YB])
        S = -(U.T @ Y)
        S[c:, c:] += K1_cc
        S = 0.5 * (S + S.T)
        lam, Q = np.linalg.eigh(S)
        self.inertia = None
        if np.abs(lam).min() <= 1e-8 * np.abs(lam).max():
            return
        self.U, self.Y, self.lam, self.Q = U, Y, lam, Q
        self.inertia = bool(np.count_nonzero(lam > 0) == c)

    def solve(self, r: np.ndarray) -> np.ndarray:
        C, c = self.C, self.C.size
        r0 = r.copy()
        r0[C] = 0.0
        z = self.lu0.solve(r0)
        rs = -(self.U.T @ z)
        rs[c:] += r[C]
        u = self.Q @ ((self.Q.T @ rs) / self.lam)
        z -= self.Y @ u
        z[C] = u[c:]
        return z


class _Bounds:
    """The QP's bounds on J d (lo_g, up_g) and on d (lo_x, up_x), with the active-set tests."""

    def __init__(self, lo_g, up_g, lo_x, up_x):
        self.lo_g, self.up_g, self.lo_x, self.up_x = lo_g, up_g, lo_x, up_x
        self.eq_g = lo_g == up_g
        self.fix_x = lo_x == up_x

    def initial_active_set(self, act_x, act_g):
        """Equalities and fixed variables active; no side active whose bound is infinite."""
        lo_g, up_g, lo_x, up_x = self.lo_g, self.up_g, self.lo_x, self.up_x
        act_x = np.where(self.fix_x, -1, act_x).astype(np.int8)
        act_g = np.where(self.eq_g, -1, act_g).astype(np.int8)
        act_x[(act_x < 0) & ~np.isfinite(lo_x)] = 0
        act_x[(act_x > 0) & ~np.isfinite(up_x)] = 0
        act_g[(act_g < 0) & ~np.isfinite(lo_g) & ~self.eq_g] = 0
        act_g[(act_g > 0) & ~np.isfinite(up_g)] = 0
        return act_x, act_g

    def corrections(self, act_x, act_g, d, jd, y_x, y_g, ftol, dtol):
        """Masks (drop_x, drop_g, add_lo, add_up, gadd_lo, gadd_up): active sides whose
        multiplier has the wrong sign, inactive sides that the step violates."""
        fix_x, eq_g = self.fix_x, self.eq_g
        bad_lo = (act_x < 0) & ~fix_x & (y_x > dtol)
        bad_up = (act_x > 0) & ~fix_x & (y_x < -dtol)
        gbad_lo = (act_g < 0) & ~eq_g & (y_g > dtol)
        gbad_up = (act_g > 0) & ~eq_g & (y_g < -dtol)
        add_lo = (act_x == 0) & (np.maximum(self.lo_x - d, 0.0) > ftol)
        add_up = (act_x == 0) & (np.maximum(d - self.up_x, 0.0) > ftol)
        gadd_lo = (act_g == 0) & (np.maximum(self.lo_g - jd, 0.0) > ftol)
        gadd_up = (act_g == 0) & (np.maximum(jd - self.up_g, 0.0) > ftol)
        return bad_lo | bad_up, gbad_lo | gbad_up, add_lo, add_up, gadd_lo, gadd_up


def _least_index_change(changes):
    """The correction masks reduced to the change of least index (variables first, then
    rows)."""
    drop_x, drop_g, add_lo, add_up, gadd_lo, gadd_up = changes
    on_x = np.flatnonzero(drop_x | add_lo | add_up)
    keep_x = np.zeros_like(drop_x)
    keep_g = np.zeros_like(drop_g)
    if on_x.size:
        keep_x[on_x[0]] = True
    else:
        keep_g[np.flatnonzero(drop_g | gadd_lo | gadd_up)[0]] = True
    return (drop_x & keep_x, drop_g & keep_g, add_lo & keep_x, add_up & keep_x,
            gadd_lo & keep_g, gadd_up & keep_g)


def _apply_corrections(act_x, act_g, changes) -> None:
    drop_x, drop_g, add_lo, add_up, gadd_lo, gadd_up = changes
    act_x[drop_x] = 0
    act_g[drop_g] = 0
    act_x[add_lo] = -1
    act_x[add_up] = 1
    act_g[gadd_lo] = -1
    act_g[gadd_up] = 1
