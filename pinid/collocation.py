"""Backward-Euler direct collocation of the gait model (the transcription, no objective).

On a fixed grid t_0 … t_{N−1} with step h, for k = 0 … N−2::

    (q_{k+1} − q_k)/h − v_{k+1} = 0
    rnea(q_{k+1}, v_{k+1}, (v_{k+1} − v_k)/h) − Sᵀτ_{k+1} − Σ Jᵀ F(q_{k+1}, v_{k+1}, v_belt,k+1) = 0

(the three root rows unactuated). Rows are scaled to order one: kinematic rows are in rad/s
(divided by h) and dynamic rows are divided by body weight. One node Function is mapped over the
grid, so the NLP is a small expression graph with sparse Jacobians and exact Hessians.

Least-squares objectives are sets of named, weighted residual terms (:class:`ResidualTerm`);
:class:`LeastSquares` derives the objective, the Gauss–Newton residuals and the rows of each
term from them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .conventions import GRAVITY_MPS2
from .model import NQ, NU, GaitModel


def node_defect_function(model: GaitModel) -> ca.Function:
    """(q_k, v_k, q_k1, v_k1, tau_k1, belt_k1, h) → 18 scaled backward-Euler defects."""
    q0, v0, q1, v1 = (ca.SX.sym(n, NQ) for n in ("q0", "v0", "q1", "v1"))
    tau, belt, h = ca.SX.sym("tau", NU), ca.SX.sym("belt"), ca.SX.sym("h")
    weight = model.mass_kg * GRAVITY_MPS2
    kinematic = (q1 - q0) / h - v1
    dynamic = model.residual(q1, v1, (v1 - v0) / h, tau, belt) / weight
    return ca.Function("backward_euler_defects", [q0, v0, q1, v1, tau, belt, h],
                       [ca.vertcat(kinematic, dynamic)])


def backward_euler_defects(model: GaitModel, q, v, tau, belt_speed, h):
    """All defects (18 (N−1)) for q, v (9 × N), tau (6 × N; column 0 unused), belt (1 × N)."""
    nodes = q.shape[1]
    mapped = node_defect_function(model).map(nodes - 1, "serial")
    h_row = h if not isinstance(h, int | float) else ca.DM(h)
    if h_row.shape == (1, 1):
        h_row = ca.repmat(h_row, 1, nodes - 1)
    defects = mapped(q[:, :-1], v[:, :-1], q[:, 1:], v[:, 1:], tau[:, 1:], belt_speed[:, 1:],
                     h_row)
    return ca.vec(defects)


@dataclass
class Variables:
    """Decision-variable layout: named blocks, each (rows × columns), scaled to order one.

    ``add`` returns the block in physical units (raw × scale). With ``stagewise=True`` blocks of
    ``nodes`` columns are interleaved node by node (stage-wise order for structure-exploiting
    solvers); other blocks follow at the end.
    """

    nodes: int
    stagewise: bool = False
    symbol: type = ca.SX
    _blocks: list = field(default_factory=list)

    def add(self, name: str, rows: int, columns: int, lower, upper, guess, scale=1.0) -> None:
        shape = (rows, columns)
        lower, upper, guess = (np.broadcast_to(np.asarray(a, float), shape).copy()
                               for a in (lower, upper, guess))
        scale = np.broadcast_to(np.asarray(scale, float), shape).copy()
        self._blocks.append((name, shape, lower, upper, np.clip(guess, lower, upper), scale))

    def build(self):
        """(x_raw, {name: physical block}, lbx, ubx, x0 raw), symbols of type ``symbol``."""
        sizes = [r * c for _, (r, c), *_ in self._blocks]
        total = int(sum(sizes))
        x = self.symbol.sym("x", total)
        order = self._order()
        blocks, lbx, ubx, x0 = {}, np.zeros(total), np.zeros(total), np.zeros(total)
        for (name, (rows, cols), lower, upper, guess, scale), index in zip(
                self._blocks, order, strict=True):
            raw = ca.reshape(x[index.ravel(order="F").tolist()], rows, cols)
            blocks[name] = raw * ca.DM(scale) if np.any(scale != 1.0) else raw
            flat = index.ravel(order="F")
            lbx[flat] = (lower / scale).ravel(order="F")
            ubx[flat] = (upper / scale).ravel(order="F")
            x0[flat] = (guess / scale).ravel(order="F")
        return x, blocks, lbx, ubx, x0

    def unpack(self, x_raw) -> dict[str, np.ndarray]:
        """Physical values of every block from a raw solution vector."""
        x_raw = np.asarray(x_raw, float).ravel()
        return {name: x_raw[index] * scale for (name, _, _, _, _, scale), index in zip(
            self._blocks, self._order(), strict=True)}

    def locate(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(indices in the raw vector, scales) of block ``name``, flattened column-major."""
        for (block, _, _, _, _, scale), index in zip(self._blocks, self._order(), strict=True):
            if block == name:
                return index.ravel(order="F"), scale.ravel(order="F")
        raise KeyError(name)

    def _order(self) -> list[np.ndarray]:
        """Index matrix (rows × columns) of every block in the raw vector."""
        indices, cursor = [None] * len(self._blocks), 0
        staged = [i for i, (_, (r, c), *_) in enumerate(self._blocks)
                  if self.stagewise and c == self.nodes]
        if staged:
            width = sum(self._blocks[i][1][0] for i in staged)
            offset = 0
            for i in staged:
                rows = self._blocks[i][1][0]
                node = np.arange(self.nodes) * width
                indices[i] = offset + np.arange(rows)[:, None] + node[None, :]
                offset += rows
            cursor = width * self.nodes
        for i, (_, (rows, cols), *_) in enumerate(self._blocks):
            if indices[i] is None:
                indices[i] = cursor + np.arange(rows * cols).reshape((rows, cols), order="F")
                cursor += rows * cols
        return indices


@dataclass(frozen=True)
class ResidualTerm:
    """One term ``weight`` · ‖``expression``‖² of a least-squares objective.

    ``expression`` is a CasADi matrix (any shape) of the decision variables; a term of weight 0
    is left out of the problem.
    """

    name: str
    weight: float
    expression: Any


@dataclass(frozen=True)
class LeastSquares:
    """f = Σ weight · ‖expression‖² over the terms, and r with f == sumsqr(r)."""

    f: Any
    residuals: Any
    terms: tuple[ResidualTerm, ...]
    rows: dict[str, slice]
    """Rows of each (non-zero-weight) term in ``residuals``, by name."""

    @classmethod
    def of(cls, terms: Sequence[ResidualTerm]) -> LeastSquares:
        names = [term.name for term in terms]
        if len(set(names)) != len(names):
            raise ValueError(f"residual term names repeat: {names}")
        active = tuple(term for term in terms if term.weight)
        f = sum(term.weight * ca.sumsqr(term.expression) for term in active)
        parts = [np.sqrt(term.weight) * ca.vec(term.expression) for term in active]
        rows, start = {}, 0
        for term, part in zip(active, parts, strict=True):
            rows[term.name] = slice(start, start + part.numel())
            start += part.numel()
        return cls(f, ca.vertcat(*parts), active, rows)

    def term(self, name: str) -> ResidualTerm:
        for term in self.terms:
            if term.name == name:
                return term
        raise KeyError(f"no residual term {name!r} (terms: {list(self.rows)})")

    def noise(self, std_by_term: dict[str, float]) -> np.ndarray:
        """Standard deviation of the noise on each residual row when each named term's
        expression entries carry white noise of ``std_by_term[name]`` (its units); rows of the
        other terms (priors, not measurements) get 0."""
        noise = np.zeros(self.residuals.numel())
        for name, std in std_by_term.items():
            noise[self.rows[name]] = np.sqrt(self.term(name).weight) * std
        return noise
