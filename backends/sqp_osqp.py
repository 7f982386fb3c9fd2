"""pinid's own SQP with OSQP subproblems.

QP at iterate x with multipliers lam (CasADi sign convention, L = f + lam_g'g + lam_x'x):

    min_d  1/2 d'P d + q'd   s.t.  lbg - g <= J d <= ubg - g,   lbx - x <= d <= ubx - x

* Hessian: exact Lagrangian Hessian H(x, lam_g), made convex *without changing the QP
  solution* by a Finsler/augmented-Lagrangian term on the equality constraints,
  P = H + delta I + mu (J_E'J_E + sum_fixed e_i e_i'), q = grad f - mu J_E' b_E.  mu is the
  smallest tried value for which a sparse LDL' (CasADi "ldl") shows P positive definite;
  delta is an inertia-correcting regularisation that grows when no mu <= mu_max works and
  shrinks after full steps.  Fallbacks/options: eigenvalue modification ("abs"/"clip") on
  the connected blocks of the Hessian sparsity graph, or Gauss-Newton (nlp.residuals).
* One persistent ``osqp.OSQP`` per QP kind per solve; P (upper-triangular CSC) and A = [J; E]
  (E selects bounded variables) have fixed sparsity patterns with structural zeros kept,
  so every ``update(Px=..., Ax=...)`` has the same lengths.  Primal and dual warm starts,
  accuracy tightened with the KKT error, polishing near the end.
* Direct KKT acceleration (equality-constrained NLPs with bounds): the QP restricted to a
  guessed active set is solved by one sparse LDU of its KKT matrix with IPOPT-style inertia
  correction (P = H + delta I, convex on the active constraints' null space); the answer is
  taken only if the QP's KKT conditions hold (every bound, multiplier signs), else OSQP
  solves the QP as above.
* Globalisation: l1 merit line search (Byrd-Nocedal-Waltz penalty update) with a
  second-order correction.  Infeasible linearisations: composite step (Gauss-Newton normal
  step, optimality QP with bounds relaxed by its residual), Levenberg-Marquardt
  restoration, local-infeasibility detection.  A step from a failed QP is never taken.
* Termination: IPOPT-like scaled KKT error <= tol with constr_viol_tol, dual_inf_tol,
  compl_inf_tol; acceptable level (acceptable_tol for acceptable_iter iterations) is
  reported as converged with a message saying so.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import osqp
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from ._functions import BufferedFunction
from .base import Backend
from .nlp import NLP
from .result import Result, Status, bound_violation

__all__ = ["SqpOsqpBackend"]

OSQP_INF = 1e30
_SOLVED = "solved"


# ============================================================================ model
class _Model:
    """CasADi functions and sparsity structures for one NLP (built once, cached)."""

    def __init__(self, nlp: NLP, hessian: str, expand: bool, eig_block_max: int,
                 with_gn: bool = False):
        kind = nlp.symbolic_type
        x = nlp.x
        p = nlp.p if nlp.p is not None else kind.sym("p", 0)
        self.n, self.m = n, m = nlp.n, nlp.m
        self.p_value = nlp.p_or_empty()
        f, g = nlp.f, nlp.g
        res = nlp.residuals
        if expand and kind is ca.MX:
            # expand f, g (and the residuals) to SX once; derivatives are then taken in SX
            # (expanding every derivative Function of the MX graph costs far more)
            outs = [f, g] + ([res] if res is not None else [])
            try:
                base = ca.Function(f"{nlp.name}_base", [x, p], outs).expand()
            except Exception:  # noqa: BLE001 - not expandable: per-Function expansion below
                base = None
            if base is not None:
                x = ca.SX.sym("x", n)
                p = ca.SX.sym("p", p.numel())
                outs = base(x, p)
                f, g = outs[0], outs[1]
                res = outs[2] if res is not None else None
                kind = ca.SX
        lam = kind.sym("lam_g", m)
        grad = ca.gradient(f, x)
        jac = ca.jacobian(g, x) if m else kind(0, n)

        def mk(name, ins, outs):
            fun = ca.Function(f"{nlp.name}_{name}", ins, outs)
            if expand and kind is ca.MX:
                try:
                    fun = fun.expand()
                except Exception:  # noqa: BLE001 - not expandable (e.g. external calls)
                    pass
            return BufferedFunction(fun)

        self.fun_fg = mk("fg", [x, p], [f, g])
        self.fun_all = mk("fgj", [x, p], [f, grad, g, jac])
        self.fun_gn = None
        if with_gn:  # Gauss-Newton Hessian beside the exact one (hessian="gn-exact")
            jr = ca.jacobian(res, x)
            self.fun_gn = mk("hess_gn", [x, p], [ca.triu(2 * ca.mtimes(jr.T, jr))])
        if hessian == "gauss-newton":
            jr = ca.jacobian(res, x)
            hess = ca.triu(2 * ca.mtimes(jr.T, jr))
            self.fun_hess = mk("hess_gn", [x, p, lam], [hess])
        else:
            hfull = ca.hessian(f + ca.dot(lam, g), x)[0]
            self.fun_hess = mk("hess_l", [x, p, lam], [ca.triu(hfull)])
        self.hessian = hessian
        self.eq_rows = np.flatnonzero(nlp.lbg == nlp.ubg)
        self.fixed = np.flatnonzero(nlp.lbx == nlp.ubx)
        self.fun_jtj = None
        self.fun_pfull = None
        if hessian == "exact":
            mu = kind.sym("mu")
            dl = kind.sym("delta")
            aug = kind(n, n)
            if self.eq_rows.size:
                je = jac[self.eq_rows.tolist(), :]
                self.fun_jtj = mk("jtj", [x, p], [ca.triu(ca.mtimes(je.T, je))])
                aug = aug + ca.mtimes(je.T, je)
            wd = kind.sym("w", n)  # diagonal augmentation (fixed and active-bound variables)
            pfull = hfull + mu * aug + ca.diag(wd) + dl * kind.eye(n)
            pfull = ca.Function(f"{nlp.name}_pfull", [x, p, lam, mu, dl, wd], [pfull])
            if expand and kind is ca.MX:
                try:
                    pfull = pfull.expand()
                except Exception:  # noqa: BLE001
                    pass
            self.fun_pfull = pfull
            self._ldl = ca.Linsol(f"{nlp.name}_ldl", "ldl", pfull.sparsity_out(0))

        js = self.fun_all.sparsity_out(3)
        self.J_indptr = np.asarray(js.colind(), dtype=np.int64)
        self.J_indices = np.asarray(js.row(), dtype=np.int64)
        hs = self.fun_hess.sparsity_out(0)
        self.H_indptr = np.asarray(hs.colind(), dtype=np.int64)
        self.H_indices = np.asarray(hs.row(), dtype=np.int64)
        self._build_hessian_structure(eig_block_max)

    # ----------------------------------------------------- convexification layout
    def _build_hessian_structure(self, eig_block_max: int):
        n = self.n
        nnz_h = self.H_indices.size
        h_cols = np.repeat(np.arange(n), np.diff(self.H_indptr))
        h_rows = self.H_indices
        # label H entries 1..nnz so lookups can tell structural entries from absent ones
        Hlab = sp.csc_matrix(
            (np.arange(1, nnz_h + 1, dtype=np.int64), h_rows, self.H_indptr), shape=(n, n)
        )
        sym = (Hlab + sp.triu(Hlab, 1).T).tocsr()  # full symmetric pattern, labels
        sym_lookup = _Lookup(sym)
        if self.hessian == "gauss-newton":
            n_comp, labels = 1, np.zeros(n, dtype=np.int64)
            eig_vars: list[np.ndarray] = []
            shift_vars = [np.arange(n)]
        else:
            n_comp, labels = connected_components(sym, directed=False)
            order = np.argsort(labels, kind="stable")
            sizes = np.bincount(labels, minlength=n_comp)
            splits = np.split(order, np.cumsum(sizes)[:-1])
            eig_vars = [c for c in splits if c.size <= eig_block_max]
            shift_vars = [c for c in splits if c.size > eig_block_max]

        # P pattern: diagonal, dense upper blocks of eig components, H entries elsewhere
        rows = [np.arange(n)]
        cols = [np.arange(n)]
        groups: dict[int, list[np.ndarray]] = {}
        for c in eig_vars:
            groups.setdefault(c.size, []).append(np.sort(c))
        self.eig_groups = []
        for s, comps in sorted(groups.items()):
            V = np.stack(comps)  # K x s (sorted var indices)
            iu, ju = np.triu_indices(s)
            rows.append(V[:, iu].ravel())
            cols.append(V[:, ju].ravel())
            self.eig_groups.append([V, iu, ju])
        shift_mask = np.zeros(n, dtype=bool)
        for c in shift_vars:
            shift_mask[c] = True
        h_shift = np.flatnonzero(shift_mask[h_cols])  # H entries inside shift components
        rows.append(h_rows)  # all H entries (exact Hessian kept for the Finsler path)
        cols.append(h_cols)
        if self.fun_jtj is not None:
            jsp = self.fun_jtj.sparsity_out(0)
            jt_cols = np.repeat(np.arange(n), np.diff(np.asarray(jsp.colind())))
            jt_rows = np.asarray(jsp.row(), dtype=np.int64)
            rows.append(jt_rows)
            cols.append(jt_cols)
        self.P_indptr, self.P_indices, pos = _pattern(rows, cols, n)

        self.P_diag_pos = pos(np.arange(n), np.arange(n))
        self.h_all_pos = pos(h_rows, h_cols)
        self.jtj_pos = pos(jt_rows, jt_cols) if self.fun_jtj is not None else None
        self.P_cols = np.repeat(np.arange(n), np.diff(self.P_indptr))
        self.P_offdiag = self.P_indices != self.P_cols
        for grp in self.eig_groups:
            V, iu, ju = grp
            K, s = V.shape
            rr = np.repeat(V[:, :, None], s, axis=2).ravel()
            cc = np.repeat(V[:, None, :], s, axis=1).ravel()
            gather = sym_lookup(rr, cc) - 1  # -1: absent
            gather[gather < 0] = nnz_h  # sentinel -> appended zero
            grp.append(gather.reshape(K, s, s))
            grp.append(pos(V[:, iu].ravel(), V[:, ju].ravel()).reshape(K, iu.size))
        self.shift_components = [
            (np.sort(cv), np.flatnonzero(np.isin(h_cols, cv))) for cv in shift_vars
        ]
        self.h_shift_idx = h_shift
        self.h_shift_pos = pos(h_rows[h_shift], h_cols[h_shift])
        self.nnz_p = self.P_indices.size
        self.nnz_h = nnz_h
        self.gn_pos = None
        if self.fun_gn is not None:
            gs = self.fun_gn.sparsity_out(0)
            g_cols = np.repeat(np.arange(n), np.diff(np.asarray(gs.colind())))
            self.gn_pos = pos(np.asarray(gs.row(), dtype=np.int64), g_cols)
            if np.any(self.gn_pos < 0):
                raise ValueError("Gauss-Newton Hessian pattern not inside the Lagrangian's")
        self.n_components = n_comp
        self.max_block = max((V.shape[1] for V, *_ in self.eig_groups), default=0)

    def kkt(self) -> _DirectKKT:
        """The direct KKT solver of this NLP (built on first use, then kept)."""
        if getattr(self, "_kkt_solver", None) is None:
            self._kkt_solver = _DirectKKT(self)
        return self._kkt_solver

    # --------------------------------------------------------------- evaluation
    def fg(self, x):
        f, g = self.fun_fg(x, self.p_value)
        return float(f[0]), g

    def all(self, x):
        f, gf, g, jnz = self.fun_all(x, self.p_value)
        return float(f[0]), gf, g, jnz

    def hess(self, x, lam_g):
        return self.fun_hess(x, self.p_value, lam_g)[0]

    def hess_gn(self, x):
        return self.fun_gn(x, self.p_value)[0]

    def jtj(self, x):
        return self.fun_jtj(x, self.p_value)[0]

    def finsler(self, hnz, jtjnz, mu: float, delta: float, dset=None) -> np.ndarray:
        """P = H + delta I + mu (J_E'J_E + sum_{i in dset} e_i e_i'): same QP solution on the
        equality-feasible set (with q shifted), convex iff the reduced Hessian is.  dset:
        fixed variables and variables on an active bound (default: fixed only)."""
        dset = self.fixed if dset is None else dset
        Px = np.zeros(self.nnz_p)
        Px[self.h_all_pos] += hnz
        if mu and jtjnz is not None:
            Px[self.jtj_pos] += mu * jtjnz
        if mu and dset.size:
            Px[self.P_diag_pos[dset]] += mu
        if delta:
            Px[self.P_diag_pos] += delta
        return Px

    def psd_checker(self, x, lam_g, dset=None):
        """Closure testing H(x, lam_g) + delta I + mu (J_E'J_E + dset) > 0 by the inertia of
        a sparse LDL' (CasADi 'ldl'); arguments are converted to DM once."""
        xd, pd, ld = ca.DM(x), ca.DM(self.p_value), ca.DM(lam_g)
        ind = np.zeros(self.n)
        ind[self.fixed if dset is None else dset] = 1.0
        L = self._ldl

        def check(mu: float, delta: float) -> bool:
            Pd = self.fun_pfull(xd, pd, ld, mu, delta, ca.DM(mu * ind))
            try:
                L.nfact(Pd)
                return int(L.neig(Pd)) == 0 and int(L.rank(Pd)) == self.n
            except Exception:  # noqa: BLE001 - factorisation breakdown: not convex
                return False

        return check

    def convexify(self, hnz: np.ndarray, mode: str, floor_rel: float, reg: float):
        """P values (upper CSC, fixed pattern) from H values; returns (Px, n_modified)."""
        Px = np.zeros(self.nnz_p)
        n_mod = 0
        hext = np.append(hnz, 0.0)
        for _V, iu, ju, gather, ppos in self.eig_groups:
            B = hext[gather]
            if mode == "none":
                Px[ppos] = B[:, iu, ju]
                continue
            w, Q = np.linalg.eigh(B)
            scale = np.maximum(np.abs(w).max(axis=1, keepdims=True), 1.0)
            floor = floor_rel * scale
            neg = w < -floor if mode != "clip" else w < floor
            if neg.any():
                n_mod += int(neg.sum())
                if mode == "abs":
                    w = np.where(neg, np.maximum(-w, floor), w)
                else:  # clip
                    w = np.where(neg, floor, w)
                B = (Q * w[:, None, :]) @ np.swapaxes(Q, 1, 2)
            Px[ppos] = B[:, iu, ju]
        if self.h_shift_idx.size:
            Px[self.h_shift_pos] = hnz[self.h_shift_idx]
            if self.hessian != "gauss-newton":
                for cv, hidx in self.shift_components:
                    lam_min = _min_eig(self, hnz, cv, hidx)
                    if lam_min < 0:
                        n_mod += 1
                        Px[self.P_diag_pos[cv]] += -lam_min + floor_rel * max(1.0, -lam_min)
        if reg:
            Px[self.P_diag_pos] += reg
        return Px, n_mod


def _pattern(rows: list, cols: list, size: int):
    """CSC pattern (indptr, indices) of the union of (rows, cols) entries in a size × size
    matrix, and ``pos(r, c)``: the position of entry (r, c) in the pattern's data array."""
    r, c = np.concatenate(rows), np.concatenate(cols)
    pat = sp.csc_matrix((np.ones(r.size), (r, c)), shape=(size, size))
    pat.sum_duplicates()
    pat.sort_indices()
    indptr, indices = pat.indptr.astype(np.int64), pat.indices.astype(np.int64)
    lookup = _Lookup(sp.csc_matrix(
        (np.arange(1, indices.size + 1, dtype=np.int64), indices, indptr), shape=(size, size)))

    def pos(rr, cc):
        return lookup(rr, cc) - 1

    return indptr, indices, pos


class _Lookup:
    """Vectorised (row, col) -> stored integer label of a sparse matrix (0 if absent)."""

    def __init__(self, M):
        M = M.tocoo()
        self.n = M.shape[1]
        keys = M.row.astype(np.int64) * self.n + M.col.astype(np.int64)
        order = np.argsort(keys)
        self.keys = keys[order]
        self.vals = np.asarray(M.data, dtype=np.int64)[order]

    def __call__(self, rr, cc):
        k = np.asarray(rr, dtype=np.int64).ravel() * self.n + np.asarray(cc, dtype=np.int64).ravel()
        i = np.searchsorted(self.keys, k)
        i = np.minimum(i, max(self.keys.size - 1, 0))
        out = np.zeros(k.size, dtype=np.int64)
        if self.keys.size:
            hit = self.keys[i] == k
            out[hit] = self.vals[i[hit]]
        return out


def _min_eig(model: _Model, hnz, cv, hidx) -> float:
    """Smallest eigenvalue of the H block on variables cv (sparse Lanczos, dense if small)."""
    n = model.n
    H = sp.csc_matrix((hnz, model.H_indices, model.H_indptr), shape=(n, n))
    H = (H + sp.triu(H, 1).T).tocsc()[cv][:, cv]
    del hidx
    try:
        if cv.size <= 2000:
            return float(np.linalg.eigvalsh(H.toarray())[0])
        from scipy.sparse.linalg import eigsh

        return float(eigsh(H, k=1, which="SA", return_eigenvectors=False, tol=1e-6)[0])
    except Exception:  # noqa: BLE001 - fall back to a Gershgorin bound
        d = H.diagonal()
        off = np.asarray(abs(H).sum(axis=1)).ravel() - np.abs(d)
        return float((d - off).min())


_MODELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _model(nlp: NLP, hessian: str, expand: bool, eig_block_max: int) -> _Model:
    per = _MODELS.setdefault(nlp, {})
    key = (hessian, expand, eig_block_max)
    if key not in per:
        if hessian == "gn-exact":
            per[key] = _Model(nlp, "exact", expand, eig_block_max, with_gn=True)
        else:
            per[key] = _Model(nlp, hessian, expand, eig_block_max)
    return per[key]


# ============================================================================ QP
@dataclass
class _QPResult:
    ok: bool
    status: str
    d: np.ndarray
    y_g: np.ndarray
    y_x: np.ndarray  # full-length bound multipliers (zeros on unbounded variables)
    iters: int
    time: float
    slack: np.ndarray | None = None  # elastic slacks: J d + s within the bounds
    polish: int = 0  # OSQP status_polish: 1 polished, -1 polishing failed, 0 not tried
    act_x: np.ndarray | None = None  # direct KKT solve: active set found (-1/0/+1)
    act_g: np.ndarray | None = None


class _QP:
    """Persistent OSQP problem with A = [J; E] (E selects bounded variables)."""

    def __init__(self, model: _Model, bounded: np.ndarray, settings: dict, elastic: bool):
        self.model = model
        n, m = model.n, model.m
        self.n, self.m = n, m
        self.bounded = bounded
        nb = bounded.size
        self.elastic = elastic
        nnz_j = model.J_indices.size
        J = sp.csc_matrix(
            (np.arange(1, nnz_j + 1, dtype=float), model.J_indices, model.J_indptr), shape=(m, n)
        )
        E = sp.csc_matrix(
            (np.full(nb, -1.0), (np.arange(nb), bounded)), shape=(nb, n)
        )  # label -1: identity rows
        if elastic:  # [d, s]: J d + s in [lo, up], s free (quadratic penalty in P)
            I_m = sp.identity(m, format="csc")
            A = sp.bmat([[J, -2.0 * I_m], [E, None]], format="csc")
            nv = n + m
        else:
            A = sp.vstack([J, E], format="csc")
            nv = n
        A.sort_indices()
        lab = A.data.copy()
        self.A_j_pos = np.empty(nnz_j, dtype=np.int64)
        jmask = lab > 0
        self.A_j_pos[(lab[jmask] - 1).astype(np.int64)] = np.flatnonzero(jmask)
        self.A_const = np.zeros(lab.size)
        self.A_const[lab == -1.0] = 1.0
        self.A_const[lab == -2.0] = 1.0
        self.A = A
        self.nv = nv
        self.nrows = A.shape[0]
        Pn = sp.csc_matrix(
            (np.zeros(model.nnz_p), model.P_indices, model.P_indptr), shape=(n, n)
        )
        if elastic:
            Pn = sp.block_diag([Pn, sp.identity(m, format="csc")], format="csc")
        self.P = Pn
        self.settings = dict(settings)
        self.solver: osqp.OSQP | None = None
        self.cur = {}

    def solve(self, Px, jnz, q, lo_g, up_g, lo_x, up_x, nu, ws_x, ws_y, osqp_updates):
        n, m = self.n, self.m
        Ax = self.A_const.copy()
        Ax[self.A_j_pos] = jnz
        b = self.bounded
        if self.elastic:  # nu: weight of 1/2 ||s||^2
            qq = np.concatenate([q, np.zeros(m)])
            Px = np.concatenate([Px, np.full(m, nu)])
            lo, up = np.concatenate([lo_g, lo_x[b]]), np.concatenate([up_g, up_x[b]])
        else:
            qq, lo, up = q, np.concatenate([lo_g, lo_x[b]]), np.concatenate([up_g, up_x[b]])
        lo = np.maximum(lo, -OSQP_INF)
        up = np.minimum(up, OSQP_INF)
        t0 = time.perf_counter()
        if self.solver is None:
            self.P.data[:] = Px
            self.A.data[:] = Ax
            self.solver = osqp.OSQP()
            s = dict(self.settings)
            s.update(osqp_updates)
            self.solver.setup(self.P, qq, self.A, lo, up, **s)
            self.cur = dict(osqp_updates)
        else:
            self.solver.update(Px=Px, Ax=Ax, q=qq, l=lo, u=up)
            changed = {k: v for k, v in osqp_updates.items() if self.cur.get(k) != v}
            if changed:
                self.solver.update_settings(**changed)
                self.cur.update(changed)
        if ws_x is not None:
            if self.elastic and ws_x.size == n:
                ws_x = np.concatenate([ws_x, np.zeros(m)])
            self.solver.warm_start(x=ws_x, y=ws_y)
        res = self.solver.solve(raise_error=False)
        dt = time.perf_counter() - t0
        info = res.info
        status = str(info.status)
        ok = status == _SOLVED
        v = np.array(res.x, copy=True)
        y = np.array(res.y, copy=True)
        ok = ok and np.isfinite(v).all() and np.isfinite(y).all()
        d = v[:n]
        y_g = y[:m]
        y_x = np.zeros(n)
        y_x[b] = y[m: m + b.size]
        res = _QPResult(ok, status, d, y_g, y_x, int(info.iter), dt,
                        polish=int(getattr(info, "status_polish", 0)))
        if self.elastic:
            res.slack = v[n:]
        return res, v, y


# ============================================================================ direct KKT
class _DirectKKT:
    """Equality-constrained QP on a guessed active set, solved exactly by one sparse LDU of
    the KKT matrix (SuperLU, symmetric order, no pivoting, iterative refinement); an
    acceleration of the OSQP path, used only when its answer passes the QP's own KKT test
    (stationarity, feasibility of every bound and inequality, multiplier signs) and the
    inertia (signs of the pivots) shows the reduced Hessian positive definite.

        [ H + delta I   J_a' ] [ d ]   [ -grad f ]
        [ J_a        -eps I  ] [ y ] = [  b_a    ]

    Variables on an active bound (fixed ones included) are eliminated (unit row, d_i =
    target); inactive inequality rows get a unit (-1) diagonal and y_j = 0, so the pattern
    and the expected inertia (n positive, m negative eigenvalues) never change.  delta is
    IPOPT's inertia correction (grows x8 from the last value / 3 until the inertia is right).
    """

    def __init__(self, model: _Model):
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
            gs = model.fun_gn.sparsity_out(0)
            self.g_r = np.asarray(gs.row(), dtype=np.int64)
            self.g_c = np.repeat(np.arange(n), np.diff(np.asarray(gs.colind())))
        off = hr != hc
        rows = [hr, hc[off], np.arange(N), n + jr, jc]
        cols = [hc, hr[off], np.arange(N), jc, n + jr]
        if self.g_r is not None:
            goff = self.g_r != self.g_c
            rows += [self.g_r, self.g_c[goff]]
            cols += [self.g_c, self.g_r[goff]]
        self.indptr, self.indices, pos = _pattern(rows, cols, N)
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
        self.delta_last = 0.0
        self.delta_min = 1e-20
        self.n_fact = 0
        self._key = None

    def _factor(self, Kx):
        """LDU of the symmetric K without pivoting (symmetric minimum-degree order); the
        signs of U's diagonal give the inertia (Sylvester).  Returns (lu, inertia ok)."""
        N = self.n + self.m
        K = sp.csc_matrix((Kx, self.indices, self.indptr), shape=(N, N))
        self.n_fact += 1
        try:
            lu = spla.splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                           options={"SymmetricMode": True})
        except RuntimeError:  # exactly singular
            return None, False
        if not np.array_equal(lu.perm_r, lu.perm_c):
            return lu, False  # not a symmetric elimination: inertia unknown
        du = lu.U.diagonal()
        good = bool(np.isfinite(du).all() and np.count_nonzero(du < 0) == self.m
                    and np.count_nonzero(du == 0) == 0)
        return lu, good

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

    def hmul(self, hnz, gn, v):
        """(H v) with H given by its upper-triangle values."""
        hr, hc, hv, *_ = self._hessian(hnz, gn)
        out = np.bincount(hr, weights=hv * v[hc], minlength=self.n)
        off = hr != hc
        out += np.bincount(hc[off], weights=hv[off] * v[hr[off]], minlength=self.n)
        return out

    def solve(self, hnz, gn, gf, jnz, lo_g, up_g, lo_x, up_x, act_x, act_g, *,
              max_tries=4, max_delta_trials=12, delta_max=1e10, refine=50, rtol=1e-9,
              delta0=0.0, mult_max=1e8):
        """act_x / act_g: -1 lower active, +1 upper active, 0 inactive (equalities and fixed
        variables are always active).  Returns (_QPResult or None, delta, info str)."""
        n, m = self.n, self.m
        J = sp.csc_matrix((jnz, self.model.J_indices, self.model.J_indptr), shape=(m, n))
        eq_g = lo_g == up_g
        fix_x = lo_x == up_x
        act_x = np.where(fix_x, -1, act_x).astype(np.int8)
        act_g = np.where(eq_g, -1, act_g).astype(np.int8)
        act_x[(act_x < 0) & ~np.isfinite(lo_x)] = 0
        act_x[(act_x > 0) & ~np.isfinite(up_x)] = 0
        act_g[(act_g < 0) & ~np.isfinite(lo_g) & ~eq_g] = 0
        act_g[(act_g > 0) & ~np.isfinite(up_g)] = 0
        gscale = max(1.0, float(np.abs(gf).max(initial=0.0)))
        bscale = max(1.0, float(np.abs(np.concatenate([lo_g[eq_g], lo_x[fix_x]])).max(
            initial=0.0)))
        t0 = time.perf_counter()
        info = ""
        delta = float(delta0)
        eps = 1e-9
        for _try in range(max_tries):
            elim = act_x != 0
            row_on = act_g != 0
            t = np.where(act_x < 0, lo_x, np.where(act_x > 0, up_x, 0.0))
            t = np.where(elim, t, 0.0)
            b = np.where(act_g < 0, lo_g, np.where(act_g > 0, up_g, 0.0))
            # ---- factorise with the inertia correction
            ok = False
            if delta == 0.0 and self.delta_last > 0.0:
                # IPOPT tries delta = 0 first; here the last correction was needed, and a
                # zero-curvature variable makes the unpivoted LDL' singular at delta = 0
                delta = max(self.delta_min, self.delta_last / 3.0)
            first = delta == 0.0
            for k in range(max_delta_trials):
                key = (delta, elim.tobytes(), row_on.tobytes())
                c = self._key
                if c is not None and c[0] is hnz and c[1] is jnz and c[2] == key:
                    Kx, lu, good = c[3], c[4], True  # factorised already (SOC)
                else:
                    Kx = self._matrix(hnz, gn, jnz, delta, eps, elim, row_on)
                    lu, good = self._factor(Kx)
                    self._key = (hnz, jnz, key, Kx, lu) if good else None
                if good:
                    ok = True
                    break
                if delta == 0.0:
                    delta = 1e-4 if self.delta_last == 0.0 else max(self.delta_min,
                                                                     self.delta_last / 3)
                else:
                    delta *= 100.0 if first and self.delta_last == 0.0 and k == 1 else 8.0
                if delta > delta_max:
                    break
            if not ok:
                return None, delta, "inertia"
            if delta > 0:
                self.delta_last = delta
            # ---- right-hand side and solve with iterative refinement (eps -> 0)
            Ht = self.hmul(hnz, gn, t) + delta * t
            rx = -gf - Ht
            rx[elim] = t[elim]
            rg = b - J @ t
            rg[~row_on] = 0.0
            rhs = np.concatenate([rx, rg])
            K0 = sp.csc_matrix((Kx, self.indices, self.indptr), shape=(n + m, n + m))
            K0 = K0 + sp.diags(np.concatenate([np.zeros(n), np.where(row_on, eps, 0.0)]))
            z = lu.solve(rhs)
            last = np.inf
            for _ in range(refine):  # (solves are cheap next to the factorisation)
                res = rhs - K0 @ z
                rn = float(np.abs(res).max(initial=0.0))
                if not np.isfinite(rn) or rn <= 1e-2 * rtol * min(gscale, bscale) \
                        or rn > 0.5 * last:
                    break
                last = rn
                z = z + lu.solve(res)
            d = z[:n]
            y_g = np.where(row_on, z[n:], 0.0)
            if not np.isfinite(z).all():
                return None, delta, "nan"
            # ---- the QP's KKT conditions (un-eliminated, no eps)
            grad = gf + self.hmul(hnz, gn, d) + delta * d + J.T @ y_g
            y_x = np.where(elim, -grad, 0.0)
            stat = float(np.abs(grad[~elim]).max(initial=0.0))
            jd = J @ d
            ftol = rtol * bscale * 10
            lo_v = np.maximum(lo_x - d, 0.0)
            up_v = np.maximum(d - up_x, 0.0)
            glo_v = np.maximum(lo_g - jd, 0.0)
            gup_v = np.maximum(jd - up_g, 0.0)
            dtol = rtol * gscale * 10
            bad_lo = (act_x < 0) & ~fix_x & (y_x > dtol)
            bad_up = (act_x > 0) & ~fix_x & (y_x < -dtol)
            gbad_lo = (act_g < 0) & ~eq_g & (y_g > dtol)
            gbad_up = (act_g > 0) & ~eq_g & (y_g < -dtol)
            add_lo = (act_x == 0) & (lo_v > ftol)
            add_up = (act_x == 0) & (up_v > ftol)
            gadd_lo = (act_g == 0) & (glo_v > ftol)
            gadd_up = (act_g == 0) & (gup_v > ftol)
            feas = max(float(np.abs(jd - b)[row_on].max(initial=0.0)),
                       float(np.abs(d - t)[elim].max(initial=0.0)))
            changes = (bad_lo | bad_up | add_lo | add_up).sum() + \
                (gbad_lo | gbad_up | gadd_lo | gadd_up).sum()
            info = (f"try {_try}: stat {stat:.1e} feas {feas:.1e} delta {delta:.1e} "
                    f"changes {int(changes)}")
            if changes == 0:
                if stat > dtol or feas > ftol:
                    return None, delta, "residual " + info
                ymax = max(float(np.abs(y_g).max(initial=0.0)),
                           float(np.abs(y_x).max(initial=0.0)))
                if ymax > mult_max * gscale:  # nearly inconsistent linearisation: OSQP's
                    return None, delta, f"multipliers {ymax:.1e} " + info  # infeasibility path
                dt = time.perf_counter() - t0
                res = _QPResult(True, "direct", d, y_g, y_x, 0, dt, act_x=act_x.copy(),
                                act_g=act_g.copy())
                return res, delta, info
            act_x[bad_lo | bad_up] = 0
            act_g[gbad_lo | gbad_up] = 0
            act_x[add_lo] = -1
            act_x[add_up] = 1
            act_g[gadd_lo] = -1
            act_g[gadd_up] = 1
        return None, delta, "active set " + info


# ============================================================================ SQP
class SqpOsqpBackend(Backend):
    """SQP with OSQP subproblems (see module docstring).

    Options
    -------
    tol, constr_viol_tol, dual_inf_tol, compl_inf_tol : KKT tolerances, IPOPT meaning
        (overall scaled error <= tol, unscaled primal/dual/complementarity each below its own).
    max_iter : SQP iterations.  hessian : ``"exact"`` (convexified Lagrangian Hessian) or
        ``"gauss-newton"`` (needs ``nlp.residuals``) or ``"auto"`` (Gauss-Newton if residuals)
        or ``"gn-exact"`` (Gauss-Newton until ``gn_switch_iters`` steps in a row are shorter
        than ``gn_switch_alpha``, a GN line search fails or the KKT error is below
        ``gn_switch_kkt``; then the exact Hessian).
    finsler_active_bounds : add variables held on a bound by their multiplier to the Finsler
        augmentation (their QP step is 0, so only convexity changes).
    trust_radius : optional box trust region |d_i| <= radius on the bounded variables
        (``trust_radius_min``/``_max``); None (default) = line search only.
    delta_on_short_step : grow the regularisation delta after short steps (default).
    convexify : ``"abs"`` (flip negative eigenvalues) or ``"clip"`` (raise them to a floor),
        applied per connected block of the Hessian sparsity graph of size <= eig_block_max;
        larger blocks get a diagonal shift by their smallest eigenvalue.
    eig_floor : relative eigenvalue floor.  hess_reg : constant added to P's diagonal.
    merit : penalty start ``nu0``; line search ``armijo``, ``backtrack``, ``alpha_min``,
        ``soc`` (second-order correction).  osqp : dict of OSQP settings; ``qp_eps_max``,
        ``qp_eps_min`` bound the adaptive QP accuracy; ``polish_below`` enables polishing
        once the KKT error is below it.  verbose : per-iteration log.  expand : expand MX
        Functions to SX.  max_wall_time : seconds.
    direct_qp : try the direct KKT solve of the QP on the guessed active set first (NLPs
        whose g rows are all equalities); ``direct_max_tries`` active-set corrections
        before OSQP takes over.
    """

    name = "sqp-osqp"

    def __init__(
        self,
        tol: float = 1e-8,
        constr_viol_tol: float = 1e-4,
        dual_inf_tol: float = 1.0,
        compl_inf_tol: float = 1e-4,
        max_iter: int = 500,
        acceptable_tol: float = 1e-6,
        acceptable_iter: int = 15,
        acceptable_constr_viol_tol: float = 1e-2,
        acceptable_dual_inf_tol: float = 1e10,
        hessian: str = "exact",
        convexify: str = "finsler",
        mu_init: float = 1e-2,
        mu_max: float = 1e5,
        delta_first: float = 1e-4,
        delta_min: float = 1e-8,
        max_delta_trials: int = 20,
        eig_floor: float = 1e-8,
        eig_block_max: int = 400,
        hess_reg: float = 0.0,
        nu0: float = 1.0,
        nu_max: float = 1e10,
        armijo: float = 1e-4,
        backtrack: float = 0.5,
        alpha_min: float = 1e-10,
        soc: bool = True,
        qp_eps_max: float = 1e-3,
        qp_eps_min: float = 1e-6,
        qp_eps_factor: float = 1e-2,
        polish_below: float = 1e-2,
        qp_max_iter: int = 4000,
        osqp: dict[str, Any] | None = None,
        verbose: bool = False,
        expand: bool = True,
        max_wall_time: float = float("inf"),
        infeasible_stall_iters: int = 5,
        restoration_prox: float = 1e-2,
        restoration_stationary_tol: float = 1e-6,
        composite_min_ratio: float = 0.1,
        normal_prox: float = 1e-8,
        elastic_weight: float = 1e3,
        infeasible_qp: str = "relaxed",
        dual_step: str = "damped",
        delta_decrease: float = 2.0,
        delta_increase: float = 4.0,
        soc_keeps_delta: bool = False,
        delta_inertia_factor: float = 2.0,
        delta_init: float = 1e-3,
        delta_on_short_step: bool = True,
        trust_radius: float | None = None,
        finsler_active_bounds: bool = True,
        gn_switch_alpha: float = 0.1,
        gn_switch_iters: int = 3,
        gn_switch_kkt: float = 0.0,
        trust_radius_min: float = 1e-6,
        trust_radius_max: float = 1e3,
        direct_qp: bool = True,
        direct_max_tries: int = 4,
    ):
        if hessian not in ("exact", "gauss-newton", "auto", "gn-exact"):
            raise ValueError("hessian must be 'exact', 'gauss-newton', 'gn-exact' or 'auto', "
                             f"got {hessian!r}")
        if convexify not in ("finsler", "abs", "clip", "none"):
            raise ValueError(f"convexify must be 'abs' or 'clip', got {convexify!r}")
        self.tol = float(tol)
        self.constr_viol_tol = float(constr_viol_tol)
        self.dual_inf_tol = float(dual_inf_tol)
        self.compl_inf_tol = float(compl_inf_tol)
        self.max_iter = int(max_iter)
        self.acceptable_tol = float(acceptable_tol)
        self.acceptable_iter = int(acceptable_iter)
        self.acceptable_constr_viol_tol = float(acceptable_constr_viol_tol)
        self.acceptable_dual_inf_tol = float(acceptable_dual_inf_tol)
        self.hessian = hessian
        self.convexify_mode = convexify
        self.mu_init = float(mu_init)
        self.mu_max = float(mu_max)
        self.delta_first = float(delta_first)
        self.delta_min = float(delta_min)
        self.max_delta_trials = int(max_delta_trials)
        self.eig_floor = float(eig_floor)
        self.eig_block_max = int(eig_block_max)
        self.hess_reg = float(hess_reg)
        self.nu0 = float(nu0)
        self.nu_max = float(nu_max)
        self.armijo = float(armijo)
        self.backtrack = float(backtrack)
        self.alpha_min = float(alpha_min)
        self.soc = bool(soc)
        self.qp_eps_max = float(qp_eps_max)
        self.qp_eps_min = float(qp_eps_min)
        self.qp_eps_factor = float(qp_eps_factor)
        self.polish_below = float(polish_below)
        self.qp_max_iter = int(qp_max_iter)
        self.osqp_settings = {
            "verbose": False,
            "warm_starting": True,
            "polishing": False,
            "adaptive_rho": True,
            "max_iter": self.qp_max_iter,  # per QP; one retry with 10x
            "eps_prim_inf": 1e-6,
            "eps_dual_inf": 1e-6,
            "polish_refine_iter": 50,
        }
        self.osqp_settings.update(osqp or {})
        self.verbose = bool(verbose)
        self.expand = bool(expand)
        self.max_wall_time = float(max_wall_time)
        self.infeasible_stall_iters = int(infeasible_stall_iters)
        self.restoration_prox = float(restoration_prox)
        self.restoration_stationary_tol = float(restoration_stationary_tol)
        self.composite_min_ratio = float(composite_min_ratio)
        self.normal_prox = float(normal_prox)
        self.elastic_weight = float(elastic_weight)
        if infeasible_qp not in ("relaxed", "elastic"):
            raise ValueError(f"infeasible_qp must be 'relaxed' or 'elastic', got {infeasible_qp!r}")
        self.infeasible_qp = infeasible_qp
        if dual_step not in ("damped", "full"):
            raise ValueError(f"dual_step must be 'damped' or 'full', got {dual_step!r}")
        self.dual_step = dual_step
        self.delta_decrease = float(delta_decrease)
        self.delta_increase = float(delta_increase)
        self.soc_keeps_delta = bool(soc_keeps_delta)
        self.delta_inertia_factor = float(delta_inertia_factor)
        self.delta_init = float(delta_init)
        self.delta_on_short_step = bool(delta_on_short_step)
        self.trust_radius = None if trust_radius is None else float(trust_radius)
        self.finsler_active_bounds = bool(finsler_active_bounds)
        self.gn_switch_alpha = float(gn_switch_alpha)
        self.gn_switch_iters = int(gn_switch_iters)
        self.gn_switch_kkt = float(gn_switch_kkt)
        self.trust_radius_min = float(trust_radius_min)
        self.trust_radius_max = float(trust_radius_max)
        self.direct_qp = bool(direct_qp)
        self.direct_max_tries = int(direct_max_tries)
        self.last_log: list[dict] = []

    # ------------------------------------------------------------------ helpers
    def _hessian_mode(self, nlp: NLP) -> str:
        if self.hessian == "auto":
            return "gauss-newton" if nlp.residuals is not None else "exact"
        if self.hessian in ("gauss-newton", "gn-exact") and nlp.residuals is None:
            raise ValueError(f"hessian={self.hessian!r} needs nlp.residuals")
        return self.hessian

    @staticmethod
    def _viol(v, lo, hi):
        return np.maximum(np.maximum(lo - v, v - hi), 0.0)

    def _kkt(self, nlp, model, x, gf, g, jnz, lam_g, lam_x):
        """IPOPT-style errors: (overall scaled, primal, dual, compl)."""
        n, m = model.n, model.m
        J = sp.csc_matrix((jnz, model.J_indices, model.J_indptr), shape=(m, n))
        dual = gf + J.T @ lam_g + lam_x
        dual_inf = float(np.abs(dual).max()) if n else 0.0
        primal = max(
            bound_violation(g, nlp.lbg, nlp.ubg), bound_violation(x, nlp.lbx, nlp.ubx)
        )

        def compl(v, lam, lo, hi):
            if v.size == 0:
                return 0.0
            lp = np.maximum(lam, 0.0)
            lm = np.maximum(-lam, 0.0)
            with np.errstate(invalid="ignore"):
                cu = np.where(np.isfinite(hi), lp * np.abs(hi - v), 0.0)
                cl = np.where(np.isfinite(lo), lm * np.abs(v - lo), 0.0)
            eq = lo == hi
            cu[eq] = 0.0
            cl[eq] = 0.0
            return float(max(cu.max(), cl.max()))

        c = max(compl(g, lam_g, nlp.lbg, nlp.ubg), compl(x, lam_x, nlp.lbx, nlp.ubx))
        s_max = 100.0
        lam1 = float(np.abs(lam_g).sum() + np.abs(lam_x).sum())
        s_d = max(s_max, lam1 / max(n + m, 1)) / s_max
        s_c = max(s_max, float(np.abs(lam_x).sum()) / max(n, 1)) / s_max
        overall = max(dual_inf / s_d, primal, c / s_c)
        return overall, primal, dual_inf, c

    @staticmethod
    def _drop_box(y_x, box_lo, box_up):
        y_x = y_x.copy()
        y_x[(box_up & (y_x > 0)) | (box_lo & (y_x < 0))] = 0.0
        return y_x

    @staticmethod
    def _project_multipliers(lam, lo, hi):
        lam = lam.copy()
        lam[(hi == np.inf) & (lam > 0)] = 0.0
        lam[(lo == -np.inf) & (lam < 0)] = 0.0
        return lam

    @staticmethod
    def _unaugment(model, qres, jd, rhs, mu, dset=None):
        """Multipliers of the un-augmented QP: with P = H + mu J_E'J_E (+ mu on fixed and
        active-bound variables, whose step target is 0) and q shifted,
        H d + grad f + J'(y + mu (J_E d - b_E)) + (y_x + mu d_D) = 0 exactly."""
        y_g, y_x = qres.y_g, qres.y_x
        dset = model.fixed if dset is None else dset
        if mu:
            y_g = y_g.copy()
            y_x = y_x.copy()
            e = model.eq_rows
            y_g[e] += mu * (jd[e] - rhs[e])
            y_x[dset] += mu * qres.d[dset]
        return y_g, y_x

    def _finsler(self, model, x, lam_g, hnz, st, dset=None):
        """P = H + delta I + mu (J_E'J_E + fixed) made PSD with the smallest tried mu; the
        regularisation delta (inertia-correction style) grows until that succeeds.
        Returns (Px or None, mu, delta, n_factorisations)."""
        jtjnz = model.jtj(x) if model.fun_jtj is not None else None
        dset = model.fixed if dset is None else dset
        has_aug = jtjnz is not None or dset.size > 0
        scale = max(1.0, float(np.abs(hnz).max(initial=0.0)))
        eps = self.eig_floor * scale
        mu_hi = self.mu_max * scale
        delta = st["delta"]
        n_fact = 0
        check = model.psd_checker(x, lam_g, dset)
        for _ in range(self.max_delta_trials):
            if has_aug:
                mu = max(st["mu"], self.mu_init * scale) if st["mu"] > 0 else 0.0
                mus = [mu]
                mu = max(mu, self.mu_init * scale)
                while mu * 10.0 <= mu_hi:
                    mu *= 10.0
                    mus.append(mu)
                if mus[-1] < mu_hi:
                    mus.append(mu_hi)
            else:
                mus = [0.0]
            for mu in mus:
                n_fact += 1
                if check(mu, delta + self.hess_reg + eps):
                    st["mu"], st["delta"] = mu, delta
                    Px = model.finsler(hnz, jtjnz, mu, delta + self.hess_reg, dset)
                    return Px, mu, delta, n_fact
            delta = max(self.delta_first * scale, self.delta_inertia_factor * delta)
        return None, 0.0, delta, n_fact

    def _fail(self, nlp, x, lam_g, lam_x, t0, msg, it=0, status=Status.FAILED):
        return Result(
            x=x, lam_g=lam_g, lam_x=lam_x, objective=float("nan"),
            constraint_violation=float("nan"), iterations=it,
            wall_time_s=time.perf_counter() - t0, status=status, message=msg, backend=self.name,
        )

    # ------------------------------------------------------------------ solve
    def solve(self, nlp, x0=None, lam_g0=None, lam_x0=None) -> Result:
        x0, lam_g0, lam_x0 = self._start(nlp, x0, lam_g0, lam_x0)
        mode = self._hessian_mode(nlp)
        t0 = time.perf_counter()
        try:
            model = _model(nlp, mode, self.expand, self.eig_block_max)
        except Exception as exc:  # noqa: BLE001
            return self._fail(nlp, x0, lam_g0, lam_x0, t0,
                              f"building CasADi functions failed: {type(exc).__name__}: {exc}")
        try:
            return self._solve(nlp, model, x0, lam_g0, lam_x0, t0)
        except Exception as exc:  # noqa: BLE001 - backends never raise on solver failure
            return self._fail(nlp, x0, lam_g0, lam_x0, t0,
                              f"SQP crashed: {type(exc).__name__}: {exc}")

    def _solve(self, nlp, model, x, lam_g, lam_x, t0) -> Result:
        lbx, ubx, lbg, ubg = nlp.lbx, nlp.ubx, nlp.lbg, nlp.ubg
        n, m = model.n, model.m
        bounded = np.flatnonzero(np.isfinite(lbx) | np.isfinite(ubx))
        x = np.clip(x, lbx, ubx)
        qp = _QP(model, bounded, self.osqp_settings, elastic=False)
        qp_el: _QP | None = None
        log: list[dict] = []
        self.last_log = log
        prof = {"eval": 0.0, "hess": 0.0, "convexify": 0.0, "qp": 0.0, "qp_iters": 0,
                "line_search": 0.0, "kkt": 0.0}
        nu = self.nu0
        ws_x = None
        ws_y = None
        stall = 0
        n_acceptable = 0
        fin = {"mu": 0.0, "delta": self.delta_init}  # Finsler / regularisation state
        composite_mode = False  # linearisation was infeasible: skip the plain QP
        rho_lm = self.restoration_prox
        delta_used = 0.0
        tr = self.trust_radius  # None: no trust region
        eps_cap = np.inf  # QP accuracy cap, lowered when an inexact step is rejected
        gn_phase = model.fun_gn is not None  # "gn-exact": Gauss-Newton until it stalls
        gn_short = 0
        prof["gn_iters"] = 0
        prof["direct"] = 0.0
        prof["direct_steps"] = 0
        prof["direct_fallbacks"] = 0
        kkt = None
        direct_fails, direct_wait = 0, 0
        if self.direct_qp and m > 0 and model.eq_rows.size == m:
            # (only for equality-constrained NLPs with bounds: with inequality rows the
            # infeasible-linearisation machinery below is tuned to OSQP's own answers)
            kkt = model.kkt()
            kkt.delta_last = 0.0  # each solve starts afresh (repeatable)
            fact0 = kkt.n_fact
        prof["build"] = time.perf_counter() - t0  # CasADi functions, patterns (first solve)
        status, message = None, ""

        te = time.perf_counter()
        f, gf, g, jnz = model.all(x)
        prof["eval"] += time.perf_counter() - te
        if not (np.isfinite(f) and np.isfinite(gf).all() and np.isfinite(g).all()):
            return self._fail(nlp, x, lam_g, lam_x, t0, "NaN/Inf in f, grad f or g at x0")
        if self.verbose:
            print(f"sqp-osqp: {nlp.name}  n={n} m={m}  hessian={model.hessian}  "
                  f"blocks={model.n_components} (max {model.max_block})  nnz(P)={model.nnz_p}")
            print(" iter        objective    inf_pr    inf_du   overall  alpha    nu    "
                  "qp_it   qp_ms  status")
        it = 0
        alpha = 0.0
        d = np.zeros(n)
        while True:
            lam_g = self._project_multipliers(lam_g, lbg, ubg)
            lam_x = self._project_multipliers(lam_x, lbx, ubx)
            tk = time.perf_counter()
            err, pr, du, co = self._kkt(nlp, model, x, gf, g, jnz, lam_g, lam_x)
            prof["kkt"] += time.perf_counter() - tk
            if (err <= self.tol and pr <= self.constr_viol_tol and du <= self.dual_inf_tol
                    and co <= self.compl_inf_tol):
                status = Status.CONVERGED
                message = (f"converged: scaled KKT error {err:.2e} <= tol {self.tol:g} "
                           f"(inf_pr {pr:.1e}, inf_du {du:.1e}, compl {co:.1e})")
                break
            acceptable = (err <= self.acceptable_tol and pr <= self.acceptable_constr_viol_tol
                          and du <= self.acceptable_dual_inf_tol)
            n_acceptable = n_acceptable + 1 if acceptable else 0
            if self.acceptable_iter > 0 and n_acceptable >= self.acceptable_iter:
                status = Status.CONVERGED
                message = (f"converged to the acceptable level only: scaled KKT error "
                           f"{err:.2e} <= acceptable_tol {self.acceptable_tol:g} for "
                           f"{n_acceptable} iterations (tol {self.tol:g} not reached)")
                break
            if it >= self.max_iter:
                status = Status.ITERATION_LIMIT
                message = f"maximum SQP iterations ({self.max_iter}) reached, KKT error {err:.2e}"
                break
            if time.perf_counter() - t0 > self.max_wall_time:
                status = Status.ITERATION_LIMIT
                message = f"wall time limit {self.max_wall_time:g}s reached, KKT error {err:.2e}"
                break

            # ---- Hessian, convexified
            if gn_phase and err <= self.gn_switch_kkt:
                gn_phase = False
            th = time.perf_counter()
            hnz = model.hess_gn(x) if gn_phase else model.hess(x, lam_g)
            prof["hess"] += time.perf_counter() - th
            if not np.isfinite(hnz).all():
                status, message = Status.FAILED, f"NaN/Inf in the Hessian at iteration {it}"
                break
            tc = time.perf_counter()
            mu_used = 0.0
            dset = model.fixed
            if self.finsler_active_bounds:
                # variables on a bound whose multiplier holds them there: their step is 0
                # in the QP solution, so mu d_i^2/2 changes nothing there but convexity
                on = ((x <= lbx) & (lam_x < 0)) | ((x >= ubx) & (lam_x > 0))
                dset = np.union1d(model.fixed, np.flatnonzero(on))
            lo_g, up_g = lbg - g, ubg - g
            lo_x, up_x = lbx - x, ubx - x
            direct = None
            direct_note = None
            if kkt is not None and tr is None and not composite_mode and direct_wait <= 0:
                # equality QP on a guessed active set (multipliers above OSQP's noise),
                # solved exactly; checked, else OSQP
                td = time.perf_counter()
                thr_x = 1e-6 * max(1.0, float(np.abs(lam_x).max(initial=0.0)))
                thr_g = 1e-6 * max(1.0, float(np.abs(lam_g).max(initial=0.0)))
                act_x = np.where(lam_x < -thr_x, -1, np.where(lam_x > thr_x, 1, 0))
                act_g = np.where(lam_g < -thr_g, -1, np.where(lam_g > thr_g, 1, 0))
                direct, delta_d, dinfo = kkt.solve(
                    hnz, gn_phase, gf, jnz, lo_g, up_g, lo_x, up_x, act_x, act_g,
                    max_tries=self.direct_max_tries)
                prof["direct"] += time.perf_counter() - td
                if direct is None:  # back off: skip 1, 2, 4, ... iterations
                    prof["direct_fallbacks"] += 1
                    direct_note = ("direct-fallback", dinfo, 0)
                    direct_fails += 1
                    direct_wait = 2 ** (direct_fails - 1)
                else:
                    direct_fails = 0
            direct_wait -= 1
            if direct is not None:
                Px = np.zeros(model.nnz_p)
                Px[model.gn_pos if gn_phase else model.h_all_pos] = hnz
                Px[model.P_diag_pos] += delta_d
                n_mod, delta_used = int(delta_d > 0), delta_d
                if gn_phase:
                    prof["gn_iters"] += 1
            tc = time.perf_counter()
            if direct is None:
                if gn_phase:  # PSD by construction
                    Px = np.zeros(model.nnz_p)
                    Px[model.gn_pos] = hnz
                    if self.hess_reg:
                        Px[model.P_diag_pos] += self.hess_reg
                    n_mod, delta_used = 0, 0.0
                    prof["gn_iters"] += 1
                elif self.convexify_mode == "finsler" and model.hessian == "exact":
                    Px, mu_used, delta_used, n_mod = self._finsler(model, x, lam_g, hnz, fin,
                                                                   dset)
                    if Px is None:  # no convex model found: eigenvalue modification
                        Px, n_mod = model.convexify(hnz, "abs", self.eig_floor, self.hess_reg)
                        mu_used = 0.0
                else:
                    mode_c = "none" if model.hessian == "gauss-newton" else self.convexify_mode
                    Px, n_mod = model.convexify(hnz, mode_c, self.eig_floor, self.hess_reg)
            prof["convexify"] += time.perf_counter() - tc
            Jfull = sp.csc_matrix((jnz, model.J_indices, model.J_indptr), shape=(m, n))

            def q_for(rhs, _J=Jfull, _mu=mu_used, _gf=gf):
                """QP gradient for equality right-hand sides rhs (Finsler shift)."""
                if not (_mu and model.eq_rows.size):
                    return _gf
                bE = np.zeros(m)
                bE[model.eq_rows] = rhs[model.eq_rows]
                return _gf - _mu * (_J.T @ bE)

            # fixed variables: x is clipped onto them, so their rhs is 0 and q is unchanged
            q = q_for(lbg - g)
            rhs_used = lbg - g

            # ---- QP
            eps = float(np.clip(self.qp_eps_factor * err, self.qp_eps_min, self.qp_eps_max))
            eps = max(min(eps, eps_cap), self.qp_eps_min)
            upd = {"eps_abs": eps, "eps_rel": eps,
                   "polishing": bool(err < self.polish_below and qp.nrows > 0),
                   "max_iter": self.qp_max_iter}
            if tr is not None:  # box trust region on the (bounded) variables
                lo_x = np.maximum(lo_x, -tr)
                up_x = np.minimum(up_x, tr)
                lo_x[model.fixed] = up_x[model.fixed] = 0.0
                box_lo, box_up = lo_x > lbx - x, up_x < ubx - x
            viol_g = self._viol(g, lbg, ubg)
            viol1 = float(viol_g.sum())
            qp_it, qp_t = 0, 0.0
            trace = []

            tag = ["qp"]

            def run(which, *args, _trace=trace, _tag=tag):
                nonlocal qp_it, qp_t
                r_, v_, y_ = which.solve(*args)
                prof["qp"] += r_.time
                prof["qp_iters"] += r_.iters
                qp_it += r_.iters
                qp_t += r_.time
                _trace.append((_tag[0], r_.status, r_.iters))
                return r_, v_, y_

            qres = None
            if direct_note is not None:
                trace.append(direct_note)
            if direct is not None:
                qres, v, y = direct, None, None
                prof["direct_steps"] += 1
                trace.append(("direct", dinfo, 0))
            elif not composite_mode:
                qres, v, y = run(qp, Px, jnz, q, lo_g, up_g, lo_x, up_x, nu, ws_x, ws_y, upd)
            relaxed = False
            restoration_step = None
            failed_kind = qres is None or (not qres.ok and (
                "infeasible" in qres.status.replace("dual", "")
                or "maximum iter" in qres.status))
            if failed_kind and m > 0 and pr > self.constr_viol_tol:
                # ---- infeasible (or hard) linearisation: composite step.  Normal step =
                # least-squares linearised violation (Gauss-Newton, tiny prox):
                #   min 1/2 rho ||d||^2 + 1/2 ||s||^2,  J d + s in [lbg-g, ubg-g], bounds;
                # then the optimality QP with the bounds relaxed by the residual s, which
                # is feasible by construction.
                if qp_el is None:
                    qp_el = _QP(model, bounded, self.osqp_settings, elastic=True)
                Pr = np.zeros(model.nnz_p)
                Pr[model.P_diag_pos] = self.normal_prox
                tag[0] = "normal"
                eps_n = float(np.clip(1e-3 * pr, self.qp_eps_min * 1e-3, eps))
                upd_n = dict(upd, eps_abs=eps_n, eps_rel=eps_n)
                qe, _, _ = run(qp_el, Pr, jnz, np.zeros(n), lo_g, up_g, lo_x, up_x, 1.0,
                               None, None, upd_n)
                if not qe.ok:
                    status = Status.FAILED
                    message = (f"normal-step QP failed at SQP iteration {it}: OSQP status "
                               f"'{qe.status}' (step rejected; QP trace {trace})")
                    break
                dist2 = float(viol_g @ viol_g)
                sn = qe.slack
                lin_pred = 0.5 * dist2 - 0.5 * float(sn @ sn)
                if lin_pred <= self.restoration_stationary_tol * 0.5 * dist2:
                    status = Status.INFEASIBLE
                    message = (f"converged to a point of local infeasibility: linearised "
                               f"constraints infeasible and the least-squares violation "
                               f"cannot be reduced (max violation {pr:.3e})")
                    break
                if lin_pred >= self.composite_min_ratio * 0.5 * dist2 and \
                        self.infeasible_qp == "relaxed":
                    margin = 1e-6 * np.abs(sn) + 1e-9
                    lo_r = lo_g - np.where(sn > 0, sn + margin, 0.0)
                    up_r = up_g - np.where(sn < 0, sn - margin, 0.0)
                    e = model.eq_rows
                    lo_r[e] = up_r[e] = lo_g[e] - sn[e]  # equalities stay equalities
                    tag[0] = "relaxed"
                    qrel, v, y = run(qp, Px, jnz, q_for(lo_r), lo_r, up_r, lo_x, up_x, nu,
                                     qe.d, ws_y, upd)
                    if qrel.ok:
                        qres, relaxed, rhs_used = qrel, True, lo_r
                if lin_pred >= self.composite_min_ratio * 0.5 * dist2 and not relaxed and \
                        self.infeasible_qp == "elastic":
                    # l2-elastic optimality QP (always feasible):
                    # min model + w/2 ||s||^2,  J d + s in [lbg-g, ubg-g]
                    tag[0] = "elastic"
                    w_el = self.elastic_weight * max(1.0, nu)
                    qel, v, y = run(qp_el, Px, jnz, q, lo_g, up_g, lo_x, up_x, w_el,
                                    qe.d, None, upd)
                    if qel.ok:
                        qres, relaxed, rhs_used = qel, True, lo_g
                        v, y = v[:n], None
                # skip the plain QP next time while the linearisation stays infeasible
                composite_mode = float(np.abs(sn).max()) > 1e-2 * self.constr_viol_tol
                if not relaxed:
                    # pure restoration: Levenberg-Marquardt step on 1/2 ||viol(g)||^2
                    Pr[model.P_diag_pos] = rho_lm
                    tag[0] = "restoration"
                    qr, _, _ = run(qp_el, Pr, jnz, np.zeros(n), lo_g, up_g, lo_x, up_x, 1.0,
                                   None, None, upd_n)
                    if not qr.ok:
                        status = Status.FAILED
                        message = (f"restoration QP failed at SQP iteration {it}: OSQP "
                                   f"status '{qr.status}' (step rejected; QP trace {trace})")
                        break
                    sr = qr.slack
                    pred_r = 0.5 * dist2 - 0.5 * float(sr @ sr) \
                        - 0.5 * rho_lm * float(qr.d @ qr.d)
                    restoration_step = (qr.d, max(pred_r, 0.0))
            elif qres is None:
                composite_mode = False
                tag[0] = "qp"
                qres, v, y = run(qp, Px, jnz, q, lo_g, up_g, lo_x, up_x, nu, ws_x, ws_y, upd)
            if restoration_step is not None:
                d_r, pred = restoration_step
                alpha = 1.0
                accepted = False
                while alpha >= self.alpha_min:
                    xt = np.clip(x + alpha * d_r, lbx, ubx)
                    _, gt = model.fg(xt)
                    if np.isfinite(gt).all():
                        vt = self._viol(gt, lbg, ubg)
                        if 0.5 * float(vt @ vt) <= 0.5 * dist2 - self.armijo * alpha * pred:
                            accepted = True
                            break
                    alpha *= self.backtrack
                if not accepted:
                    status = Status.INFEASIBLE
                    message = (f"feasibility restoration stalled at SQP iteration {it}: no "
                               f"decrease of the violation along the restoration step "
                               f"(local infeasibility, max violation {pr:.3e})")
                    break
                rho_lm = max(rho_lm / 10.0, 1e-10) if alpha >= 1.0 else min(rho_lm * 10, 1e6)
                x = xt
                ws_x, ws_y = None, None
                te = time.perf_counter()
                f, gf, g, jnz = model.all(x)
                prof["eval"] += time.perf_counter() - te
                it += 1
                new_viol = self._viol(g, lbg, ubg)
                stall = stall + 1 if 0.5 * float(new_viol @ new_viol) > \
                    (1 - 1e-6) * 0.5 * dist2 else 0
                log.append(dict(iter=it, objective=f, inf_pr=pr, inf_du=du, kkt=err,
                                alpha=alpha, nu=nu, qp_iters=qp_it, qp_time=qp_t,
                                qp_status=trace[-1][1], restoration=True, soc=False,
                                hess_mod=0, trace=trace))
                if self.verbose:
                    print(f"{it:5d} {f:16.9e} {pr:9.2e} {du:9.2e} {err:9.2e} {alpha:6.1e} "
                          f"{nu:7.1e} {qp_it:6d} {1e3 * qp_t:7.1f}  {trace[-1][1]} R")
                if stall >= self.infeasible_stall_iters:
                    status = Status.INFEASIBLE
                    message = (f"feasibility restoration stalled for {stall} iterations at "
                               f"max violation {bound_violation(g, lbg, ubg):.3e} "
                               f"(local infeasibility)")
                    break
                continue
            if not qres.ok and not relaxed and ("maximum iter" in qres.status
                                                or qres.status == "solved inaccurate"):
                upd2 = dict(upd, max_iter=10 * self.qp_max_iter)
                tag[0] = "retry"
                prev = qres, v, y
                qres, v, y = run(qp, Px, jnz, q, lo_g, up_g, lo_x, up_x, nu, v, y, upd2)
                if not qres.ok and prev[0].status == "solved inaccurate" and \
                        qres.status not in ("solved inaccurate",):
                    qres, v, y = prev
                if not qres.ok and qres.status == "solved inaccurate" and \
                        np.isfinite(qres.d).all():
                    qres.ok = True  # met OSQP's relaxed tolerances; the line search decides
            if not qres.ok:
                status = Status.FAILED
                message = (f"QP subproblem failed at SQP iteration {it}: OSQP status "
                           f"'{qres.status}' (step rejected; QP trace {trace})")
                break

            d = qres.d
            jd = sp.csc_matrix((jnz, model.J_indices, model.J_indptr), shape=(m, n)) @ d
            y_g, y_x = self._unaugment(model, qres, jd, rhs_used, mu_used, dset)
            if tr is not None:  # a trust-region face is no bound of the NLP
                y_x = self._drop_box(y_x, box_lo, box_up)
            # ---- merit penalty update (Byrd-Nocedal-Waltz)
            lin1 = float(self._viol(g + jd, lbg, ubg).sum())
            P = sp.csc_matrix((Px, model.P_indices, model.P_indptr), shape=(n, n))
            dPd = float(d @ (P @ d) + d @ (sp.triu(P, 1) @ d))
            if mu_used:  # curvature of H itself, without the (solution-neutral) augmentation
                dPd -= mu_used * (float(jd[model.eq_rows] @ jd[model.eq_rows])
                                  + float(d[dset] @ d[dset]))
            dPd = max(dPd, 0.0)
            gd = float(gf @ d)
            nu = max(nu, 1.1 * float(np.abs(y_g).max(initial=0.0)))
            red = viol1 - lin1
            if red > 0:
                nu = max(nu, (gd + 0.5 * dPd) / (0.9 * red))
            nu = min(nu, self.nu_max)
            dphi = gd - nu * red
            phi0 = f + nu * viol1

            # ---- line search on phi = f + nu * ||viol(g)||_1 (x stays within bounds)
            tl = time.perf_counter()
            alpha = 1.0
            accepted = False
            small = float(np.abs(d).max(initial=0.0)) <= 1e-14 * (1 + np.abs(x).max(initial=0))
            if dphi >= 0:
                dphi = -1e-12 * max(1.0, abs(phi0))
            soc_used = False
            # IPOPT-like relaxation, scaled by the rounding noise of f and ||viol||_1 (sums of
            # ~n terms), so that Newton steps near the solution are not refused for noise
            roundoff = 10.0 * np.finfo(float).eps * max(1.0, abs(phi0)) * np.sqrt(max(n, 1))
            while alpha >= self.alpha_min:
                xt = np.clip(x + alpha * d, lbx, ubx)
                ft, gt = model.fg(xt)
                if np.isfinite(ft) and np.isfinite(gt).all():
                    phit = ft + nu * float(self._viol(gt, lbg, ubg).sum())
                    if phit <= phi0 + self.armijo * alpha * dphi + roundoff or small:
                        accepted = True
                        break
                    if alpha == 1.0 and self.soc and m > 0 and not relaxed:
                        # second-order correction: J d_c in bounds - (g(x+d) - J d)
                        corr = gt - jd
                        q_s = q_for(lbg - corr)
                        Jfull_s = Jfull
                        if direct is not None:  # same factorisation, new right-hand side
                            td = time.perf_counter()
                            qs, _, _ = kkt.solve(
                                hnz, gn_phase, gf, jnz, lbg - corr, ubg - corr, lo_x, up_x,
                                direct.act_x, direct.act_g,
                                max_tries=self.direct_max_tries, delta0=delta_d)
                            prof["direct"] += time.perf_counter() - td
                            if qs is None:
                                qs = _QPResult(False, "direct failed", d, y_g, y_x, 0, 0.0)
                        else:
                            qs, _, _ = qp.solve(Px, jnz, q_s, lbg - corr, ubg - corr, lo_x,
                                                up_x, nu, v, y, upd)
                        prof["qp"] += qs.time
                        prof["qp_iters"] += qs.iters
                        qp_it += qs.iters
                        trace.append(("soc", qs.status, qs.iters))
                        qp_t += qs.time
                        if qs.ok:
                            xs = np.clip(x + qs.d, lbx, ubx)
                            fs, gs = model.fg(xs)
                            if np.isfinite(fs) and np.isfinite(gs).all():
                                phis = fs + nu * float(self._viol(gs, lbg, ubg).sum())
                                if phis <= phi0 + self.armijo * dphi + roundoff:
                                    d = qs.d
                                    jds = Jfull_s @ d
                                    y_g, y_x = self._unaugment(model, qs, jds, lbg - corr,
                                                               mu_used, dset)
                                    if tr is not None:
                                        y_x = self._drop_box(y_x, box_lo, box_up)
                                    xt = xs
                                    accepted = True
                                    soc_used = True
                                    break
                alpha *= self.backtrack
            prof["line_search"] += time.perf_counter() - tl
            if not accepted and gn_phase:  # Gauss-Newton direction useless: exact Hessian
                gn_phase = False
                it += 1
                log.append(dict(iter=it, objective=f, inf_pr=pr, inf_du=du, kkt=err,
                                alpha=0.0, nu=nu, qp_iters=qp_it, qp_time=qp_t,
                                qp_status=qres.status, relaxed=False, soc=False,
                                hess_mod=0, mu=0.0, polish=qres.polish, trace=trace,
                                delta=0.0, trust_radius=tr, qp_eps=eps))
                continue
            if not accepted and eps > self.qp_eps_min * (1 + 1e-9) and not relaxed:
                # an inexact QP step need not descend: keep x, take the QP's multipliers
                # and solve the next QP 100x more accurately
                eps_cap = eps * 1e-2
                lam_g, lam_x = y_g, y_x
                ws_x, ws_y = None, np.concatenate([y_g, y_x[bounded]])
                it += 1
                log.append(dict(iter=it, objective=f, inf_pr=pr, inf_du=du, kkt=err,
                                alpha=0.0, nu=nu, qp_iters=qp_it, qp_time=qp_t,
                                qp_status=qres.status, relaxed=False, soc=False,
                                hess_mod=n_mod, mu=mu_used, polish=qres.polish, trace=trace,
                                delta=delta_used, trust_radius=tr, qp_eps=eps))
                if self.verbose:
                    print(f"{it:5d} {f:16.9e} {pr:9.2e} {du:9.2e} {err:9.2e} {0.0:6.1e} "
                          f"{nu:7.1e} {qp_it:6d} {1e3 * qp_t:7.1f}  {qres.status} "
                          f"(step rejected, QP eps -> {eps_cap:.0e})")
                continue
            if not accepted:
                if acceptable:
                    status = Status.CONVERGED
                    message = (f"converged to the acceptable level only: no further merit "
                               f"decrease possible at scaled KKT error {err:.2e} <= "
                               f"acceptable_tol {self.acceptable_tol:g} (tol {self.tol:g} "
                               f"not reached)")
                    break
                status = Status.FAILED
                message = (f"line search failed at SQP iteration {it} (KKT error {err:.2e}, "
                           f"directional derivative {dphi:.2e})")
                break

            # ---- trust radius: the accepted step length after a short step, doubled
            # after a full step that reached the box
            if tr is not None:
                dmax = float(np.abs(xt - x).max(initial=0.0))
                if alpha >= 1.0:
                    if dmax >= 0.5 * tr:
                        tr = min(self.trust_radius_max, 2.0 * tr)
                elif alpha < 1.0:
                    tr = max(self.trust_radius_min, dmax)
            # ---- Gauss-Newton phase ends after gn_switch_iters short steps in a row
            if gn_phase:
                gn_short = gn_short + 1 if alpha < self.gn_switch_alpha else 0
                if gn_short >= self.gn_switch_iters:
                    gn_phase = False
            # ---- regularisation update: shrink after full steps, grow after short ones
            elif self.convexify_mode == "finsler" and direct is None:
                sc = max(1.0, float(np.abs(hnz).max(initial=0.0)))
                if alpha >= 1.0 and not (soc_used and self.soc_keeps_delta):
                    fin["delta"] = fin["delta"] / self.delta_decrease
                    if fin["delta"] < self.delta_min * sc:
                        fin["delta"] = 0.0
                elif alpha < 1.0 and self.delta_on_short_step:
                    fin["delta"] = max(self.delta_increase * fin["delta"],
                                       self.delta_first * sc)
            # ---- accept
            x = xt
            if self.dual_step == "full" or alpha >= 1.0:
                lam_g, lam_x = y_g, y_x
            else:  # damped like the primal step
                lam_g = lam_g + alpha * (y_g - lam_g)
                lam_x = lam_x + alpha * (y_x - lam_x)
            ws_x = (1.0 - alpha) * d if not soc_used else None
            ws_y = np.concatenate([y_g, y_x[bounded]])
            te = time.perf_counter()
            f, gf, g, jnz = model.all(x)
            prof["eval"] += time.perf_counter() - te
            it += 1
            row = dict(iter=it, objective=f, inf_pr=pr, inf_du=du, kkt=err, alpha=alpha,
                       nu=nu, qp_iters=qp_it, qp_time=qp_t, qp_status=qres.status,
                       relaxed=relaxed, soc=soc_used, hess_mod=n_mod, mu=mu_used,
                       polish=qres.polish, trace=trace,
                       delta=delta_used, trust_radius=tr)
            log.append(row)
            if self.verbose:
                flag = ("R" if relaxed else "") + ("S" if soc_used else "")
                print(f"{it:5d} {f:16.9e} {pr:9.2e} {du:9.2e} {err:9.2e} {alpha:6.1e} "
                      f"{nu:7.1e} {qp_it:6d} {1e3 * qp_t:7.1f}  {qres.status} {flag}")
            if not (np.isfinite(f) and np.isfinite(g).all()):
                status, message = Status.FAILED, f"NaN/Inf at iteration {it}"
                break
            stall = 0

        wall = time.perf_counter() - t0
        if kkt is not None:
            prof["direct_factorisations"] = kkt.n_fact - fact0
        viol = max(bound_violation(g, lbg, ubg), bound_violation(x, lbx, ubx))
        prof["total"] = wall
        if self.verbose:
            print(f"sqp-osqp: {status.value}: {message}")
            print("  time: " + ", ".join(f"{k} {v:.3f}" for k, v in prof.items()
                                         if k != "qp_iters") + f", qp_iters {prof['qp_iters']}")
        return Result(
            x=x, lam_g=lam_g, lam_x=lam_x, objective=float(f), constraint_violation=viol,
            iterations=it, wall_time_s=wall, status=status, message=message,
            backend=self.name, stats={"profile": prof, "log": log, "nu": nu},
        )
