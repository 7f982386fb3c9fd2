"""Fixed sparsity patterns: union patterns with position lookups, and the layout of the
QP Hessian P (eigen-decomposed blocks, shifted blocks, Finsler and Gauss-Newton entries)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

__all__ = ["Lookup", "union_pattern", "HessianLayout"]


class Lookup:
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


def union_pattern(rows: list, cols: list, size: int):
    """CSC pattern (indptr, indices) of the union of (rows, cols) entries in a size × size
    matrix, and ``pos(r, c)``: the position of entry (r, c) in the pattern's data array."""
    r, c = np.concatenate(rows), np.concatenate(cols)
    pat = sp.csc_matrix((np.ones(r.size), (r, c)), shape=(size, size))
    pat.sum_duplicates()
    pat.sort_indices()
    indptr, indices = pat.indptr.astype(np.int64), pat.indices.astype(np.int64)
    lookup = Lookup(sp.csc_matrix(
        (np.arange(1, indices.size + 1, dtype=np.int64), indices, indptr), shape=(size, size)))

    def pos(rr, cc):
        return lookup(rr, cc) - 1

    return indptr, indices, pos


def csc_entries(sparsity) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of a CasADi Sparsity's nonzeros, in CasADi's (column-major) order."""
    rows = np.asarray(sparsity.row(), dtype=np.int64)
    cols = np.repeat(np.arange(sparsity.size2()), np.diff(np.asarray(sparsity.colind())))
    return rows, cols


class HessianLayout:
    """Where the upper-triangular H entries (and J_E'J_E, Gauss-Newton ones) sit in P.

    The connected components of H's sparsity graph of size <= eig_block_max are
    eigen-decomposed (``eig_groups``: per block size s, [V (K x s variable indices), iu, ju,
    gather (K x s x s positions in H's values, nnz_h = absent), P positions]); larger ones
    (``shift_components``) get a diagonal shift by their smallest eigenvalue.
    """

    def __init__(self, n: int, H_indptr, H_indices, gauss_newton: bool, eig_block_max: int,
                 jtj_sparsity=None, gn_sparsity=None):
        self.n = n
        self.nnz_h = nnz_h = H_indices.size
        h_cols = np.repeat(np.arange(n), np.diff(H_indptr))
        h_rows = H_indices
        # label H entries 1..nnz so lookups can tell structural entries from absent ones
        Hlab = sp.csc_matrix(
            (np.arange(1, nnz_h + 1, dtype=np.int64), h_rows, H_indptr), shape=(n, n)
        )
        sym = (Hlab + sp.triu(Hlab, 1).T).tocsr()  # full symmetric pattern, labels
        eig_vars, shift_vars = self._components(sym, gauss_newton, eig_block_max)
        jtj = csc_entries(jtj_sparsity) if jtj_sparsity is not None else None
        pos = self._pattern(eig_vars, h_rows, h_cols, jtj)
        self.P_diag_pos = pos(np.arange(n), np.arange(n))
        self.h_all_pos = pos(h_rows, h_cols)
        self.jtj_pos = pos(*jtj) if jtj is not None else None
        self.P_cols = np.repeat(np.arange(n), np.diff(self.P_indptr))
        self.P_offdiag = self.P_indices != self.P_cols
        self._gather(Lookup(sym), pos)
        shift_mask = np.zeros(n, dtype=bool)
        for c in shift_vars:
            shift_mask[c] = True
        h_shift = np.flatnonzero(shift_mask[h_cols])  # H entries inside shift components
        self.shift_components = [
            (np.sort(cv), np.flatnonzero(np.isin(h_cols, cv))) for cv in shift_vars
        ]
        self.h_shift_idx = h_shift
        self.h_shift_pos = pos(h_rows[h_shift], h_cols[h_shift])
        self.nnz_p = self.P_indices.size
        self.gn_pos = None
        if gn_sparsity is not None:
            self.gn_pos = pos(*csc_entries(gn_sparsity))
            if np.any(self.gn_pos < 0):
                raise ValueError("Gauss-Newton Hessian pattern not inside the Lagrangian's")
        self.max_block = max((V.shape[1] for V, *_ in self.eig_groups), default=0)

    def _components(self, sym, gauss_newton: bool, eig_block_max: int):
        """(eig_vars, shift_vars): variable sets of the small and the large components."""
        n = self.n
        if gauss_newton:
            self.n_components = 1
            return [], [np.arange(n)]
        n_comp, labels = connected_components(sym, directed=False)
        self.n_components = n_comp
        order = np.argsort(labels, kind="stable")
        sizes = np.bincount(labels, minlength=n_comp)
        splits = np.split(order, np.cumsum(sizes)[:-1])
        return ([c for c in splits if c.size <= eig_block_max],
                [c for c in splits if c.size > eig_block_max])

    def _pattern(self, eig_vars, h_rows, h_cols, jtj):
        """P pattern: diagonal, dense upper blocks of eig components, H (and J_E'J_E)
        entries elsewhere; sets P_indptr/P_indices and eig_groups, returns ``pos``."""
        n = self.n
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
        rows.append(h_rows)  # all H entries (exact Hessian kept for the Finsler path)
        cols.append(h_cols)
        if jtj is not None:
            rows.append(jtj[0])
            cols.append(jtj[1])
        self.P_indptr, self.P_indices, pos = union_pattern(rows, cols, n)
        return pos

    def _gather(self, sym_lookup: Lookup, pos) -> None:
        """Complete each eig group with its H gather indices and P positions."""
        for grp in self.eig_groups:
            V, iu, ju = grp
            K, s = V.shape
            rr = np.repeat(V[:, :, None], s, axis=2).ravel()
            cc = np.repeat(V[:, None, :], s, axis=1).ravel()
            gather = sym_lookup(rr, cc) - 1  # -1: absent
            gather[gather < 0] = self.nnz_h  # sentinel -> appended zero
            grp.append(gather.reshape(K, s, s))
            grp.append(pos(V[:, iu].ravel(), V[:, ju].ravel()).reshape(K, iu.size))
