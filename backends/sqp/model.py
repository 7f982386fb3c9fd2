"""CasADi functions of one NLP (f, g, derivatives, Hessians) and their fixed patterns."""

from __future__ import annotations

import weakref

import casadi as ca
import numpy as np

from .._functions import BufferedFunction
from ..nlp import NLP
from ..separable import derivative_functions
from .kkt import DirectKKT
from .sparsity import HessianLayout, csc_entries, union_pattern

__all__ = ["Model", "ModelCache"]


def _expanded(fun: ca.Function, expand: bool, kind) -> ca.Function:
    """``fun`` expanded to SX when asked for and the graph is MX (else unchanged)."""
    if expand and kind is ca.MX:
        try:
            return fun.expand()
        except Exception:  # noqa: BLE001 - not expandable (e.g. external calls)
            pass
    return fun


def _symbols(nlp: NLP, expand: bool):
    """(kind, x, p, f, g, residuals) of the NLP; with ``expand`` an MX NLP's f, g and
    residuals are expanded to SX once, so derivatives are taken in SX (expanding every
    derivative Function of the MX graph costs far more)."""
    kind = nlp.symbolic_type
    x = nlp.x
    p = nlp.p if nlp.p is not None else kind.sym("p", 0)
    f, g, res = nlp.f, nlp.g, nlp.residuals
    if expand and kind is ca.MX:
        outs = [f, g] + ([res] if res is not None else [])
        try:
            base = ca.Function(f"{nlp.name}_base", [x, p], outs).expand()
        except Exception:  # noqa: BLE001 - not expandable: per-Function expansion instead
            base = None
        if base is not None:
            x = ca.SX.sym("x", nlp.n)
            p = ca.SX.sym("p", p.numel())
            outs = base(x, p)
            f, g = outs[0], outs[1]
            res = outs[2] if res is not None else None
            kind = ca.SX
    return kind, x, p, f, g, res


class Model:
    """CasADi functions and sparsity structures for one NLP (built once, cached).

    hessian: "exact" (Lagrangian Hessian) or "gauss-newton" (2 J_r'J_r); ``with_gn``
    builds the Gauss-Newton Hessian beside the exact one (hessian="gn-exact")."""

    def __init__(self, nlp: NLP, hessian: str, expand: bool, eig_block_max: int,
                 with_gn: bool = False, separable: bool = False):
        self.n, self.m = nlp.n, nlp.m
        self.p_value = nlp.p_or_empty()
        self.eq_rows = np.flatnonzero(nlp.lbg == nlp.ubg)
        self.fixed = np.flatnonzero(nlp.lbx == nlp.ubx)
        self.hessian = hessian
        self.fun_jtj = None
        self.fun_pfull = None
        self.fun_gn = None
        self.separable = bool(separable and nlp.separable is not None and hessian == "exact"
                              and not with_gn)
        if self.separable:
            self._node_functions(nlp)
        else:
            self._flat_functions(nlp, hessian, expand, with_gn)
        js = self.fun_all.sparsity_out(3)
        self.J_indptr = np.asarray(js.colind(), dtype=np.int64)
        self.J_indices = np.asarray(js.row(), dtype=np.int64)
        # H's pattern with every diagonal entry (a barrier term's curvature goes there);
        # CasADi's values are scattered into it when it lacks some
        hr, hc = csc_entries(self.fun_hess.sparsity_out(0))
        diag = np.arange(self.n)
        self.H_indptr, self.H_indices, pos = union_pattern([hr, diag], [hc, diag], self.n)
        self._h_scatter = pos(hr, hc) if self.H_indices.size > hr.size else None
        self.h_diagonal = pos(diag, diag)
        self.layout = HessianLayout(
            self.n, self.H_indptr, self.H_indices, hessian == "gauss-newton", eig_block_max,
            jtj_sparsity=self.fun_jtj.sparsity_out(0) if self.fun_jtj is not None else None,
            gn_sparsity=self.fun_gn.sparsity_out(0) if self.fun_gn is not None else None)
        self.nnz_p = self.layout.nnz_p
        self._kkt_solver = None

    def _node_functions(self, nlp: NLP) -> None:
        """f, g and their derivatives from the NLP's node-separable rows (node Jacobians
        and Hessians, compiled to C for large NLPs: :func:`backends.separable.
        derivative_functions`), not from the flattened graph."""
        n, m = self.n, self.m
        derivatives = derivative_functions(nlp, hessian=True)
        x, p = ca.MX.sym("x", n), ca.MX.sym("p", self.p_value.size)
        lam = ca.MX.sym("lam_g", m)
        f, grad = derivatives["grad_f"](x, p)
        g, jac = derivatives["jac_g"](x, p)
        upper = derivatives["hess_lag"](x, p, 1.0, lam)

        def mk(name, ins, outs):
            return BufferedFunction(ca.Function(f"{nlp.name}_{name}", ins, outs))

        self.fun_fg = mk("fg", [x, p], [f, g])
        self.fun_all = mk("fgj", [x, p], [f, grad, g, jac])
        self.fun_hess = mk("hess_l", [x, p, lam], [upper])
        hfull = upper + upper.T - ca.diag(ca.diag(upper))
        self._finsler_functions(nlp.name, ca.MX, x, p, lam, jac, hfull, mk, False)

    def _flat_functions(self, nlp: NLP, hessian: str, expand: bool, with_gn: bool) -> None:
        """f, g and their derivatives from the NLP's whole graph (expanded to SX)."""
        kind, x, p, f, g, res = _symbols(nlp, expand)
        n, m = self.n, self.m
        lam = kind.sym("lam_g", m)
        grad = ca.gradient(f, x)
        jac = ca.jacobian(g, x) if m else kind(0, n)

        def mk(name, ins, outs):
            return BufferedFunction(
                _expanded(ca.Function(f"{nlp.name}_{name}", ins, outs), expand, kind))

        self.fun_fg = mk("fg", [x, p], [f, g])
        self.fun_all = mk("fgj", [x, p], [f, grad, g, jac])
        if with_gn:
            jr = ca.jacobian(res, x)
            self.fun_gn = mk("hess_gn", [x, p], [ca.triu(2 * ca.mtimes(jr.T, jr))])
        if hessian == "gauss-newton":
            jr = ca.jacobian(res, x)
            hess = ca.triu(2 * ca.mtimes(jr.T, jr))
            self.fun_hess = mk("hess_gn", [x, p, lam], [hess])
        else:
            hfull = ca.hessian(f + ca.dot(lam, g), x)[0]
            self.fun_hess = mk("hess_l", [x, p, lam], [ca.triu(hfull)])
        if hessian == "exact":
            self._finsler_functions(nlp.name, kind, x, p, lam, jac, hfull, mk, expand)

    def _finsler_functions(self, name, kind, x, p, lam, jac, hfull, mk, expand):
        """J_E'J_E and the full P = H + mu (J_E'J_E) + diag(w) + delta I with its sparse
        LDL' (the convexity test of the Finsler convexification)."""
        n = self.n
        mu = kind.sym("mu")
        dl = kind.sym("delta")
        aug = kind(n, n)
        if self.eq_rows.size:
            je = jac[self.eq_rows.tolist(), :]
            self.fun_jtj = mk("jtj", [x, p], [ca.triu(ca.mtimes(je.T, je))])
            aug = aug + ca.mtimes(je.T, je)
        wd = kind.sym("w", n)  # diagonal augmentation (fixed and active-bound variables)
        pfull = hfull + mu * aug + ca.diag(wd) + dl * kind.eye(n)
        pfull = ca.Function(f"{name}_pfull", [x, p, lam, mu, dl, wd], [pfull])
        self.fun_pfull = _expanded(pfull, expand, kind)
        self.ldl = ca.Linsol(f"{name}_ldl", "ldl", self.fun_pfull.sparsity_out(0))

    def kkt(self):
        """The direct KKT solver of this NLP (built on first use, then kept)."""
        if self._kkt_solver is None:
            self._kkt_solver = DirectKKT(self)
        return self._kkt_solver

    # --------------------------------------------------------------- evaluation
    def fg(self, x):
        f, g = self.fun_fg(x, self.p_value)
        return float(f[0]), g

    def all(self, x):
        f, gf, g, jnz = self.fun_all(x, self.p_value)
        return float(f[0]), gf, g, jnz

    def hess(self, x, lam_g):
        values = self.fun_hess(x, self.p_value, lam_g)[0]
        if self._h_scatter is None:
            return values
        out = np.zeros(self.H_indices.size)
        out[self._h_scatter] = values
        return out

    def hess_gn(self, x):
        return self.fun_gn(x, self.p_value)[0]

    def jtj(self, x):
        return self.fun_jtj(x, self.p_value)[0]


class ModelCache:
    """Models of the NLPs one backend has solved, built once per NLP and option set; an
    entry goes with its NLP (weak keys)."""

    def __init__(self):
        self._per_nlp: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def get(self, nlp: NLP, hessian: str, expand: bool, eig_block_max: int,
            separable: bool = False) -> Model:
        per = self._per_nlp.setdefault(nlp, {})
        key = (hessian, expand, eig_block_max, separable)
        if key not in per:
            if hessian == "gn-exact":
                per[key] = Model(nlp, "exact", expand, eig_block_max, with_gn=True)
            else:
                per[key] = Model(nlp, hessian, expand, eig_block_max, separable=separable)
        return per[key]

    def models(self, nlp: NLP) -> dict:
        """The models built for ``nlp``, by (hessian, expand, eig_block_max, separable)."""
        return dict(self._per_nlp.get(nlp, {}))

    def __len__(self) -> int:
        return len(self._per_nlp)

    def __getstate__(self):  # a pickled backend (e.g. sent to a worker) starts empty:
        return {}  # CasADi functions and weak references do not travel

    def __setstate__(self, state):
        self.__init__()
