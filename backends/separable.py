"""Constraint rows that are one small function applied node by node, and their derivatives.

Transcribed optimal-control problems are *partially separable*: each constraint row depends on
the variables of one node or one interval, through a node function that is the same at every
node (Griewank & Toint, "On the unconstrained optimization of partially separable functions",
1982). :class:`SeparableRows` declares such rows::

    g[:m] = R · vec(φ_1(z_1, d_1), …, φ_K(z_K, d_K)),   z = S_x x + S_p p + c

with R and S constant sparse matrices (found from the affine input expressions). Their exact
derivatives are then the node function's own Jacobian and Lagrangian Hessian, generated once
for one node (a few hundred inputs at most), mapped over the nodes, and scattered into the
NLP's sparsity by one constant sparse matrix each::

    ∂g/∂x = R · blockdiag(∂φ_k/∂z) · S_x
    ∇²_xx (μᵀg) = S_xᵀ · blockdiag(∇²_zz (μ_kᵀφ_k)) · S_x,   μ = Rᵀλ

instead of differentiating the whole flattened graph, whose Hessian grows to millions of
instructions and takes long to generate on NLPs of thousands of unknowns.
Rows after the first m and the objective are differentiated as a flat SX graph (they are
cheap there: tracking terms and priors).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy import sparse

from .compiled import compiled_all

__all__ = ["NodeGroup", "SeparableRows", "derivative_functions"]


@dataclass(frozen=True, eq=False)
class NodeGroup:
    """``function`` applied at K nodes: output column k = function(inputs[:, k], data[:, k]).

    ``function``: (z (n_z), d (n_d)) → (n_out), expandable to SX; ``inputs``: n_z × K MX,
    affine in the NLP's x and p; ``data``: n_d × K numbers (n_d may be 0).
    """

    function: ca.Function
    inputs: ca.MX
    data: np.ndarray

    @property
    def nodes(self) -> int:
        return int(self.inputs.shape[1])

    @property
    def n_out(self) -> int:
        return int(self.function.size1_out(0))

    def outputs(self) -> ca.MX:
        """n_out × K MX of the group's outputs."""
        mapped = self.function.map(self.nodes, "serial")
        return mapped(self.inputs, ca.DM(np.asarray(self.data, float).reshape(-1, self.nodes)))


class SeparableRows:
    """The first ``m`` rows of an NLP's g: ``row_map`` · vec of the groups' outputs (each group's
    n_out × K outputs column by column, the groups in order). ``row_map`` (m × Σ n_out K,
    sparse) defaults to the identity."""

    def __init__(self, groups: Sequence[NodeGroup], row_map: sparse.spmatrix | None = None):
        self.groups = tuple(groups)
        if not self.groups:
            raise ValueError("SeparableRows needs at least one NodeGroup")
        for index, group in enumerate(self.groups):
            if group.function.n_in() != 2 or group.function.n_out() != 1:
                raise ValueError(f"group {index}: the node function must map (z, d) to one "
                                 f"output, got {group.function}")
            if group.function.size1_in(0) != group.inputs.shape[0]:
                raise ValueError(f"group {index}: inputs have {group.inputs.shape[0]} rows, "
                                 f"the function takes {group.function.size1_in(0)}")
        width = sum(group.n_out * group.nodes for group in self.groups)
        self.row_map = sparse.identity(width, format="csc") if row_map is None else (
            sparse.csc_matrix(row_map))
        if self.row_map.shape[1] != width:
            raise ValueError(f"row_map has {self.row_map.shape[1]} columns, the groups' "
                             f"outputs {width}")

    @property
    def m(self) -> int:
        return int(self.row_map.shape[0])

    @property
    def nodes(self) -> int:
        """Nodes of all groups."""
        return sum(group.nodes for group in self.groups)

    def expression(self) -> ca.MX:
        """The rows as an MX column (use it as the first rows of the NLP's g)."""
        outputs = ca.vertcat(*[ca.vec(group.outputs()) for group in self.groups])
        return ca.mtimes(ca.DM(self.row_map), outputs)


def _affine(expression: ca.MX, x: ca.MX, p: ca.MX | None):
    """(S_x csr, S_p csr, c) with vec(expression) = S_x x + S_p p + c; raises if not affine."""
    flat = ca.vec(expression)
    symbols = [x] + ([p] if p is not None else [])
    jacobians = [ca.jacobian(flat, s) for s in symbols]
    evaluate = ca.Function("affine", symbols, [flat, *jacobians])
    zero = [np.zeros(s.numel()) for s in symbols]
    c, *matrices = evaluate(*zero)
    rng = np.random.default_rng(0)
    probe = [rng.standard_normal(s.numel()) for s in symbols]
    value, *again = evaluate(*probe)
    linear = sum(np.array(ca.mtimes(m, ca.DM(v))).ravel() for m, v in zip(matrices, probe,
                                                                          strict=True))
    c = np.array(c).ravel()
    changed = (_largest(sparse.csc_matrix(a.sparse()) - sparse.csc_matrix(b.sparse())) > 1e-12
               for a, b in zip(matrices, again, strict=True))
    if any(changed) or not np.allclose(
            np.array(value).ravel(), c + linear, rtol=1e-10, atol=1e-10):
        raise ValueError("a NodeGroup's inputs must be affine in the NLP's x and p")
    as_csr = [sparse.csr_matrix(m.sparse()) for m in matrices]
    for m in as_csr:
        m.eliminate_zeros()
    s_p = as_csr[1] if p is not None else sparse.csr_matrix((flat.numel(), 0))
    return as_csr[0], s_p, c


def _largest(matrix: sparse.spmatrix) -> float:
    return float(abs(matrix).max()) if matrix.nnz else 0.0


def _node_sx(function: ca.Function):
    z = ca.SX.sym("z", function.size1_in(0))
    d = ca.SX.sym("d", function.size1_in(1))
    return z, d, function(z, d)


def _scatter(left: sparse.csc_matrix, right: sparse.csr_matrix, rows: np.ndarray,
             cols: np.ndarray, upper: bool):
    """Sparsity and scatter matrix A of Σ_e w_e · left[:, rows_e] ⊗ right[cols_e, :]: the
    result's nonzeros (column-major) = A · w. With ``upper`` only entries i ≤ j are kept."""
    left_count = np.diff(left.indptr)[rows]
    right_count = np.diff(right.indptr)[cols]
    per = left_count * right_count
    entry = np.repeat(np.arange(len(rows)), per)
    offset = np.arange(per.sum()) - np.repeat(np.cumsum(per) - per, per)
    left_pos = left.indptr[rows[entry]] + offset // right_count[entry]
    right_pos = right.indptr[cols[entry]] + offset % right_count[entry]
    i, j = left.indices[left_pos], right.indices[right_pos]
    value = left.data[left_pos] * right.data[right_pos]
    if upper:
        keep = i <= j
        i, j, value, entry = i[keep], j[keep], value[keep], entry[keep]
    n_rows, n_cols = left.shape[0], right.shape[1]
    key = j.astype(np.int64) * n_rows + i
    unique, position = np.unique(key, return_inverse=True)
    row, col = unique % n_rows, unique // n_rows
    colind = np.searchsorted(col, np.arange(n_cols + 1))
    pattern = ca.Sparsity(n_rows, n_cols, colind.tolist(), row.tolist())
    scatter = sparse.csc_matrix((value, (position, entry)), shape=(len(unique), len(rows)))
    return pattern, scatter


COMPILE_FROM_NODES = 300
"""``compile="auto"`` compiles the node derivatives when the groups have this many nodes in all:
compiling takes seconds per function, which small problems do not win back."""
COMPILE_GROUP_NODES = 20
"""With ``compile="auto"``, groups of fewer nodes stay interpreted."""


def derivative_functions(nlp, hessian: bool = True,
                         compile: bool | str = "auto") -> dict[str, ca.Function]:
    """``nlpsol`` options ``grad_f``, ``jac_g`` (and ``hess_lag`` if ``hessian``) for an NLP
    whose first rows are ``nlp.separable``; the rest of g and f are differentiated flat.

    ``compile``: the node Jacobians and Hessians as compiled C (:func:`backends.compiled.compiled`,
    cached on disk); ``"auto"``: when the groups have :data:`COMPILE_FROM_NODES` nodes or more."""
    if compile not in (True, False, "auto"):
        raise ValueError(f"compile must be True, False or 'auto', got {compile!r}")
    rows: SeparableRows = nlp.separable
    x, p = nlp.x, nlp.p
    m = rows.m
    n_p = 0 if p is None else p.numel()
    xs, ps = ca.MX.sym("x", nlp.n), ca.MX.sym("p", n_p)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", nlp.m)
    inputs = [x] + ([p] if p is not None else [])
    flat_gradient, flat_jacobian, flat_hessian = _flat_derivatives(nlp, inputs, m, n_p)
    nodes = _NodeDerivatives.of(rows, x, p, xs, ps)
    if compile is True or (compile == "auto" and rows.nodes >= COMPILE_FROM_NODES):
        nodes.compile(rows, hessian, every_group=compile is True)
    jac_pattern, jac_scatter, hess_pattern, hess_scatter = nodes.scatters(rows)

    p_args = [xs, ps]
    g_call = ca.Function("g", inputs, [nlp.g])(*([xs] + ([ps] if p is not None else [])))
    f_rest, grad_f = flat_gradient(xs, ps)
    jac_rest = flat_jacobian(xs, ps)
    jac_values = ca.vertcat(*[ca.vec(jac_node.map(group.nodes, "serial")(
        z_k, ca.DM(np.asarray(group.data, float).reshape(-1, group.nodes))))
        for jac_node, group, z_k in zip(nodes.jac_nodes, rows.groups, nodes.node_inputs,
                                        strict=True)])
    jac_sep = ca.MX(jac_pattern, ca.mtimes(ca.DM(jac_scatter), jac_values))
    options = {
        "grad_f": ca.Function("nlp_grad_f", p_args, [f_rest, grad_f], ["x", "p"],
                              ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", p_args, [g_call, ca.vertcat(jac_sep, jac_rest)],
                             ["x", "p"], ["g", "jac_g_x"]),
    }
    if hessian:
        hess_sep = ca.MX(hess_pattern, ca.mtimes(ca.DM(hess_scatter),
                                                 nodes.hessian_values(rows, lam_g[:m])))
        hess_rest = flat_hessian(xs, ps, lam_f, lam_g[m:])
        options["hess_lag"] = ca.Function(
            "nlp_hess_l", [xs, ps, lam_f, lam_g], [hess_sep + hess_rest],
            ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    return options


def _flat_derivatives(nlp, inputs: list, m: int, n_p: int
                      ) -> tuple[ca.Function, ca.Function, ca.Function]:
    """(gradient, Jacobian, upper-triangle Lagrangian Hessian) of the flat part — f and the
    rows after ``m`` — as one SX graph each, of (x, p[, lam_f, lam_rest])."""
    rest = ca.Function("rest", inputs, [nlp.f, nlp.g[m:]]).expand()
    x_sx, p_sx = ca.SX.sym("x", nlp.n), ca.SX.sym("p", n_p)
    f_sx, g_sx = rest(*([x_sx] + ([p_sx] if nlp.p is not None else [])))
    lam_f_sx, lam_rest_sx = ca.SX.sym("lam_f"), ca.SX.sym("lam_rest", nlp.m - m)
    lagrangian = lam_f_sx * f_sx + ca.dot(lam_rest_sx, g_sx)
    # One function per use, so a gradient or Jacobian call does not also evaluate the Hessian.
    flat_gradient = ca.Function("flat_gradient", [x_sx, p_sx], [f_sx, ca.gradient(f_sx, x_sx)])
    flat_jacobian = ca.Function("flat_jacobian", [x_sx, p_sx], [ca.jacobian(g_sx, x_sx)])
    flat_hessian = ca.Function("flat_hessian", [x_sx, p_sx, lam_f_sx, lam_rest_sx],
                               [ca.triu(ca.hessian(lagrangian, x_sx)[0])])
    return flat_gradient, flat_jacobian, flat_hessian


@dataclass(eq=False)
class _NodeDerivatives:
    """The separable part, group by group: each group's affine input selection and node
    inputs (n_z × K, MX of the NLP's x, p), its node Jacobian and Hessian functions, and where
    their nonzeros go (row, column and, for the mirrored Hessian entries, value indices)."""

    selections: list
    node_inputs: list
    jac_nodes: list
    hess_nodes: list
    jac_rows: list
    jac_cols: list
    hess_rows: list
    hess_cols: list
    hess_sources: list
    hess_values: int = 0

    @classmethod
    def of(cls, rows: SeparableRows, x, p, xs, ps) -> _NodeDerivatives:
        parts = cls(*([] for _ in range(9)))
        n_p = 0 if p is None else p.numel()
        out_offset = in_offset = 0
        for group in rows.groups:
            s_x, s_p, c = _affine(group.inputs, x, p)
            parts.selections.append(s_x)
            K, n_z, n_out = group.nodes, group.inputs.shape[0], group.n_out
            z_all = ca.mtimes(ca.DM(sparse.csc_matrix(s_x)), xs) + ca.DM(c)
            if n_p:
                z_all = z_all + ca.mtimes(ca.DM(sparse.csc_matrix(s_p)), ps)
            parts.node_inputs.append(ca.reshape(z_all, n_z, K))
            z, d, out = _node_sx(group.function)
            jac = ca.jacobian(out, z)
            mu = ca.SX.sym("mu", n_out)
            hess = ca.triu(ca.hessian(ca.dot(mu, out), z)[0])
            parts.jac_nodes.append(
                ca.Function("node_jacobian", [z, d], [ca.vertcat(*jac.nonzeros())]))
            parts.hess_nodes.append(
                ca.Function("node_hessian", [z, d, mu], [ca.vertcat(*hess.nonzeros())]))
            node = np.arange(K)
            jr, jc = jac.sparsity().get_triplet()
            parts.jac_rows.append((out_offset + node[:, None] * n_out + np.asarray(jr, int)
                                   ).ravel())
            parts.jac_cols.append((in_offset + node[:, None] * n_z + np.asarray(jc, int)
                                   ).ravel())
            parts._add_hessian_entries(hess, node, in_offset, n_z)
            out_offset += n_out * K
            in_offset += n_z * K
        return parts

    def _add_hessian_entries(self, hess, node: np.ndarray, in_offset: int, n_z: int) -> None:
        hr, hc = (np.asarray(a, int) for a in hess.sparsity().get_triplet())
        # Each off-diagonal entry of the node's upper triangle stands for both (a, b), (b, a).
        off = hr != hc
        a, b = np.concatenate([hr, hc[off]]), np.concatenate([hc, hr[off]])
        source = np.concatenate([np.arange(len(hr)), np.flatnonzero(off)])
        self.hess_rows.append((in_offset + node[:, None] * n_z + a).ravel())
        self.hess_cols.append((in_offset + node[:, None] * n_z + b).ravel())
        self.hess_sources.append((self.hess_values + node[:, None] * len(hr) + source).ravel())
        self.hess_values += len(hr) * len(node)

    def compile(self, rows: SeparableRows, hessian: bool, every_group: bool) -> None:
        """Replace the node functions by compiled C (all groups with ``every_group``)."""
        # Groups of a few nodes (a boundary node) are not worth a compiler run.
        chosen = [i for i, group in enumerate(rows.groups)
                  if every_group or group.nodes >= COMPILE_GROUP_NODES]
        functions = [self.jac_nodes[i] for i in chosen] + (
            [self.hess_nodes[i] for i in chosen] if hessian else [])
        fast = iter(compiled_all(functions))
        for i in chosen:
            self.jac_nodes[i] = next(fast)
        for i in chosen if hessian else ():
            self.hess_nodes[i] = next(fast)

    def scatters(self, rows: SeparableRows):
        """(Jacobian pattern, its scatter, Hessian pattern, its scatter) into the NLP's
        sparsity: the scatters map the stacked node values to the pattern's nonzeros."""
        s_x_all = sparse.vstack(self.selections, format="csr")
        jac_pattern, jac_scatter = _scatter(rows.row_map, s_x_all, np.concatenate(self.jac_rows),
                                            np.concatenate(self.jac_cols), upper=False)
        s_x_t = sparse.csc_matrix(s_x_all.T)
        hess_pattern, hess_scatter = _scatter(s_x_t, s_x_all, np.concatenate(self.hess_rows),
                                              np.concatenate(self.hess_cols), upper=True)
        # The mirrored entries share their node value: fold the columns back onto the values.
        sources = np.concatenate(self.hess_sources)
        fold = sparse.csc_matrix((np.ones(len(sources)), (np.arange(len(sources)), sources)),
                                 shape=(len(sources), self.hess_values))
        return jac_pattern, jac_scatter, hess_pattern, sparse.csc_matrix(hess_scatter @ fold)

    def hessian_values(self, rows: SeparableRows, lam_rows):
        """The stacked node Hessian values at the multipliers ``lam_rows`` of the first m rows
        (each node's mu = Rᵀλ)."""
        mu_all = ca.mtimes(ca.DM(sparse.csc_matrix(rows.row_map.T)), lam_rows)
        values, start = [], 0
        for hess_node, group, z_k in zip(self.hess_nodes, rows.groups, self.node_inputs,
                                         strict=True):
            size = group.n_out * group.nodes
            mu_k = ca.reshape(mu_all[start:start + size], group.n_out, group.nodes)
            start += size
            values.append(ca.vec(hess_node.map(group.nodes, "serial")(
                z_k, ca.DM(np.asarray(group.data, float).reshape(-1, group.nodes)), mu_k)))
        return ca.vertcat(*values)
