"""The QP subproblem on OSQP: one persistent solver per QP kind per solve, fixed patterns."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
import osqp
import scipy.sparse as sp

from .qpresult import QPResult

if TYPE_CHECKING:  # (for type hints; the model does not import this module)
    from .model import Model

__all__ = ["QPResult", "OsqpQP", "OSQP_INF"]

OSQP_INF = 1e30
_SOLVED = "solved"


class OsqpQP:
    """Persistent OSQP problem with A = [J; E] (E selects bounded variables).

    P (upper-triangular CSC) and A keep their structural zeros, so every
    ``update(Px=..., Ax=...)`` has the same lengths.  ``elastic``: variables [d, s] with
    J d + s within the bounds and 1/2 nu ||s||^2 in the objective (always feasible)."""

    def __init__(self, model: Model, bounded: np.ndarray, settings: dict, elastic: bool):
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
        if elastic:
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
        lay = model.layout
        Pn = sp.csc_matrix((np.zeros(lay.nnz_p), lay.P_indices, lay.P_indptr), shape=(n, n))
        if elastic:
            Pn = sp.block_diag([Pn, sp.identity(m, format="csc")], format="csc")
        self.P = Pn
        self.settings = dict(settings)
        self.solver: osqp.OSQP | None = None
        self.cur = {}

    def _data(self, Px, jnz, q, lo_g, up_g, lo_x, up_x, nu):
        """OSQP's (Px, Ax, q, l, u) for these values (elastic: nu weighs 1/2 ||s||^2)."""
        m = self.m
        Ax = self.A_const.copy()
        Ax[self.A_j_pos] = jnz
        b = self.bounded
        if self.elastic:
            qq = np.concatenate([q, np.zeros(m)])
            Px = np.concatenate([Px, np.full(m, nu)])
            lo, up = np.concatenate([lo_g, lo_x[b]]), np.concatenate([up_g, up_x[b]])
        else:
            qq, lo, up = q, np.concatenate([lo_g, lo_x[b]]), np.concatenate([up_g, up_x[b]])
        return Px, Ax, qq, np.maximum(lo, -OSQP_INF), np.minimum(up, OSQP_INF)

    def _load(self, Px, Ax, qq, lo, up, osqp_updates) -> None:
        """Set up OSQP on the first call, else update its data and changed settings."""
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

    def reset_rho(self) -> None:
        """Back to the ADMM step size of the setup (OSQP keeps it in its settings),
        forgetting what adaptive rho learnt on earlier QPs."""
        if self.solver is not None:
            self.solver.update_settings(rho=self.solver.settings.rho)

    def solve(self, Px, jnz, q, lo_g, up_g, lo_x, up_x, nu, ws_x, ws_y, osqp_updates):
        """Solve the QP with bounds lo <= J d <= up (rows) and lo_x <= d <= up_x; warm
        start (ws_x, ws_y) if given.  Returns (QPResult, OSQP's x, OSQP's y)."""
        n, m = self.n, self.m
        data = self._data(Px, jnz, q, lo_g, up_g, lo_x, up_x, nu)
        t0 = time.perf_counter()
        self._load(*data, osqp_updates)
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
        y_x = np.zeros(n)
        y_x[self.bounded] = y[m: m + self.bounded.size]
        res = QPResult(ok, status, v[:n], y[:m], y_x, int(info.iter), dt,
                       polish=int(getattr(info, "status_polish", 0)))
        if self.elastic:
            res.slack = v[n:]
        return res, v, y
