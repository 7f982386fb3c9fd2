"""The closed-loop collocation problem shared by synthetic trials and identification.

Unknowns: q, v (9 × N), open-loop torques (6 × N; zero where the PD drives the swing hip and
knee) and, when identifying, the six gains. Constraints: backward-Euler dynamics of the model
driven by τ = τ_open + PD(reference − state) (Eq. 6), the reference coming from foot placement
(Eq. 3) → swing path (Eq. 4) → IK (Eq. 5) of each closed-loop swing. The reference rate is the
backward difference of the reference between nodes (consistent with backward Euler).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy import sparse
from scipy.sparse import csc_matrix

from backends import NLP, Backend
from backends.separable import NodeGroup, SeparableRows

from .collocation import LeastSquares, ResidualTerm, Variables, node_defect_function
from .controller import SwingController, pd_torque
from .conventions import GRAVITY_MPS2
from .errors import InputError
from .events import CONTACT_THRESHOLD_BW
from .gains import GAIN_BOUNDS, GAIN_NAMES, Gains
from .limits import EFFORT_LIMIT_NM, VELOCITY_LIMIT_RADPS, joint_bounds
from .model import NQ, NU, GaitModel
from .phases import PhaseSchedule
from .swing_path import SwingPath

TORQUE_SCALE_NM = 100.0
GAIN_SCALES = np.array([1.0, 1.0, 1000.0, 100.0, 1000.0, 100.0])
OPEN_LOOP_TORQUE_BOUND_NM = EFFORT_LIMIT_NM
IPOPT_OPTIONS = {"mumps_pivot_order": 2}
"""IPOPT options pinid solves its closed loops with (synthesis and identification; a user's
options override them). MUMPS's approximate-minimum-fill ordering (2) instead of its automatic
choice: on the identification NLP of hundreds of nodes and more it cuts IPOPT's own work per
iteration by about a third (on small ones it makes no difference)."""


def check_closed_loop_backend(backend: Backend) -> Backend:
    """``backend``, or an :class:`~pinid.errors.InputError` if it solves only NLPs posed stage
    by stage (:attr:`backends.Backend.needs_stages`): the closed loop is not (the gains and each
    swing's toe-off configuration are unknowns shared by many nodes, and backward Euler is
    implicit in the next state)."""
    if getattr(backend, "needs_stages", False):
        raise InputError("backend", f"{backend.name} needs a stage-wise NLP, and pinid's closed "
                         "loop is not posed stage by stage (shared gains and toe-off "
                         "configurations, implicit backward Euler)", "ipopt or sqp-osqp")
    return backend


def masked_torque_rate(tau_open, active: np.ndarray, sample_rate_hz: float):
    """Open-loop torque rates (kN m/s, 6 × (N − 2)) between consecutive active nodes, else 0.

    ``active`` (6 × N booleans, :meth:`PhaseSchedule.torque_active`) masks the rows that are
    open-loop at both nodes, so the switch to PD control at swing start is not penalised.
    Muscle torques are smooth; without this prior the free stance torques follow the
    measurement noise, and through the swing reference (which depends on the stance leg's
    velocity) they let the swing leg follow it too.
    """
    # Column 0 does not enter the backward-Euler dynamics, so it is left out.
    both = ca.DM((active[:, 2:] & active[:, 1:-1]).astype(float))
    rate = (tau_open[:, 2:] - tau_open[:, 1:-1]) * (sample_rate_hz / 1000.0)
    return rate * both


def torque_knots(nodes: int, interval: int, breaks=()) -> np.ndarray:
    """Node indices of the knots of piecewise-linear open-loop torques: every ``interval``
    nodes, the last node, and the nodes ``breaks`` (sorted, without repeats)."""
    knots = np.union1d(np.arange(0, nodes, interval), [nodes - 1])
    return np.union1d(knots, np.asarray(breaks, dtype=int)).astype(int)


def phase_change_nodes(active: np.ndarray) -> np.ndarray:
    """The nodes on both sides of every switch between open-loop and PD control (``active``:
    6 × N, :meth:`PhaseSchedule.torque_active`): a toe-off's and a heel strike's last node of
    the old phase and first node of the new one."""
    switch = np.flatnonzero((active[:, 1:] != active[:, :-1]).any(axis=0)) + 1
    return np.union1d(switch - 1, switch).astype(int)


def knot_basis(nodes: int, interval: int, breaks=()) -> np.ndarray:
    """Linear-interpolation matrix B (knots × nodes): torques at the nodes = knot values @ B;
    knots as :func:`torque_knots`."""
    knots = torque_knots(nodes, interval, breaks)
    basis = np.zeros((len(knots), nodes))
    for i in range(len(knots)):
        hat = np.zeros(len(knots))
        hat[i] = 1.0
        basis[i] = np.interp(np.arange(nodes), knots, hat)
    return basis


def _reference_function(controller: SwingController, side: str) -> ca.Function:
    q, v, q_start = (ca.SX.sym(n, NQ) for n in ("q", "v", "q_start"))
    phase, left, p1, p2 = (ca.SX.sym(n) for n in ("phase", "time_left", "P1", "P2"))
    hip, knee = controller.reference(q, v, q_start, side, phase, left, p1, p2)
    return ca.Function(f"swing_reference_{side}", [q, v, q_start, phase, left, p1, p2],
                       [ca.vertcat(hip, knee)])


@dataclass
class ClosedLoopProblem:
    """A built closed-loop NLP and what is needed to read its solution."""

    nlp: NLP
    variables: Variables
    torque: ca.Function  # x_raw → total joint torques (6 × N, N m)
    reference: ca.Function  # x_raw → swing references (4 × N: r hip, r knee, l hip, l knee)
    free_gains: bool
    open_loop_torque: ca.Function  # x_raw → open-loop torques (6 × N, N m)
    least_squares: LeastSquares | None = None
    """The objective's named residual terms, when it is a least-squares objective."""

    def unpack(self, x_raw) -> dict[str, np.ndarray]:
        values = self.variables.unpack(x_raw)
        values["tau_open"] = np.array(self.open_loop_torque(x_raw))
        values["tau_total"] = np.array(self.torque(x_raw))
        values["reference"] = np.array(self.reference(x_raw))
        if self.free_gains:
            values["gains"] = values["gains"].ravel()
        return values


def _add_open_loop_torques(variables: Variables, active: np.ndarray, tau_guess: np.ndarray,
                           torque_bound_nm: float, torque_knot_interval: int | None,
                           knots_at_phase_changes: bool = False) -> np.ndarray | None:
    """Add the open-loop torque unknowns: per node, or knot values of piecewise-linear torques
    (then the knot basis is returned), with knots also at the phase changes if
    ``knots_at_phase_changes``."""
    nodes = variables.nodes
    if torque_knot_interval is None:
        torque_limit = np.where(active, torque_bound_nm, 0.0)
        variables.add("tau_open", NU, nodes, -torque_limit, torque_limit, tau_guess,
                      TORQUE_SCALE_NM)
        return None
    if not 1 <= int(torque_knot_interval) <= nodes - 1:
        raise InputError("torque_knot_interval", f"{torque_knot_interval} is out of range",
                         f"1 to {nodes - 1} nodes")
    breaks = phase_change_nodes(active) if knots_at_phase_changes else ()
    basis = knot_basis(nodes, int(torque_knot_interval), breaks)
    # A knot is free for a joint where its hat function touches an open-loop node.
    used = (active.astype(float) @ basis.T) > 0
    knot_limit = np.where(used, torque_bound_nm, 0.0)
    knot_guess = np.zeros((NU, len(basis)))
    for row in range(NU):
        columns = active[row]
        if columns.any():
            design = basis[used[row]][:, columns].T
            knot_guess[row, used[row]] = np.linalg.lstsq(design, tau_guess[row, columns],
                                                         rcond=None)[0]
    variables.add("tau_knots", NU, len(basis), -knot_limit, knot_limit, knot_guess,
                  TORQUE_SCALE_NM)
    return basis


def _swing_pd_torques(schedule: PhaseSchedule, controller: SwingController, q, v, gain_vector,
                      h: float):
    """(PD torques 6 × N, zero outside the closed-loop swings; swing references 4 × N)."""
    nodes = schedule.nodes
    p1, p2, kp_hip, kd_hip, kp_knee, kd_knee = (gain_vector[i] for i in range(6))
    pd_rows, references = [], []
    for side, rows in (("r", (0, 1)), ("l", (3, 4))):
        hip_index, knee_index = 3 + rows[0], 3 + rows[1]
        swinging = schedule.swinging[side]
        mask = ca.DM(swinging.astype(float)).T
        start = schedule.start[side]
        progress, left = schedule.progress[side], schedule.time_left_s[side]
        previous = np.maximum(np.arange(nodes) - 1, 0)
        # The swing phase one node earlier: h / T before.
        step = np.where(swinging, h / _swing_duration_s(schedule, side, h), 0.0)
        reference = _reference_function(controller, side).map(nodes, "serial")
        q_start = q[:, start.tolist()]
        now = reference(q, v, q_start, ca.DM(progress).T, ca.DM(left).T, p1, p2)
        before = reference(q[:, previous.tolist()], v[:, previous.tolist()], q_start,
                           ca.DM(progress - step).T, ca.DM(left + h * swinging).T, p1, p2)
        rate = (now - before) / h
        hip_pd = kp_hip * (now[0, :] - q[hip_index, :]) + kd_hip * (rate[0, :] - v[hip_index, :])
        knee_pd = kp_knee * (now[1, :] - q[knee_index, :]) + kd_knee * (
            rate[1, :] - v[knee_index, :])
        pd_rows.append((rows, hip_pd * mask, knee_pd * mask))
        references.append(now * ca.repmat(mask, 2, 1))
    zero = ca.MX.zeros(1, nodes)
    pd = [zero] * NU
    for (hip_row, knee_row), hip_pd, knee_pd in pd_rows:
        pd[hip_row], pd[knee_row] = hip_pd, knee_pd
    return ca.vertcat(*pd), ca.vertcat(*references)


def _contact_bounds(schedule: PhaseSchedule, margin_bw: float, threshold_bw: float):
    """(lower, upper) of each leg's vertical load (body weights; right's N rows, then left's):
    at least ``margin_bw`` above ``threshold_bw`` at the schedule's contact nodes and as far
    below it elsewhere; free at the nodes ``schedule.constrained`` leaves out."""
    lbg, ubg = [], []
    for side in ("r", "l"):
        on = schedule.contact[side]
        held = np.ones_like(on) if schedule.constrained is None else schedule.constrained[side]
        lbg.append(np.where(on & held, threshold_bw + margin_bw, -np.inf))
        ubg.append(np.where(~on & held, threshold_bw - margin_bw, np.inf))
    return lbg, ubg


def vertical_loads_bw(model: GaitModel, q: np.ndarray, v: np.ndarray,
                      belt_speed_mps: np.ndarray) -> np.ndarray:
    """(2 × N) vertical contact load of the right and left leg (body weights) of a motion
    (q, v: 9 × N)."""
    q_sym, v_sym, belt = ca.SX.sym("q", NQ), ca.SX.sym("v", NQ), ca.SX.sym("belt")
    loads = ca.Function("loads", [q_sym, v_sym, belt], [_vertical_loads(model, q_sym, v_sym,
                                                                        belt)])
    nodes = q.shape[1]
    return np.array(loads.map(nodes)(q, v, np.asarray(belt_speed_mps, float)[None, :]))


def _node_function(model: GaitModel, controller: SwingController, sides: tuple[str, ...],
                   with_loads: bool, h: float) -> ca.Function:
    """One node k ≥ 1 of the closed loop: z = (q_{k−1}, v_{k−1}, q_k, v_k, τ_open,k, then for
    each swinging side its toe-off configuration, then the six gains if any side swings),
    d = (belt speed, then per swinging side: phase, time left, phase step h / T) → the 18
    backward-Euler defects of the interval ending at k (Eq. 6's torques), then the two legs'
    vertical loads at k (body weights) if ``with_loads``."""
    q0, v0, q1, v1 = (ca.SX.sym(n, NQ) for n in ("q0", "v0", "q1", "v1"))
    tau_open = ca.SX.sym("tau_open", NU)
    starts = [ca.SX.sym(f"q_start_{side}", NQ) for side in sides]
    gains = ca.SX.sym("gains", NU if sides else 0)
    belt = ca.SX.sym("belt")
    timing = [ca.SX.sym(f"timing_{side}", 3) for side in sides]
    pd = [ca.SX(0)] * NU
    for side, q_start, times in zip(sides, starts, timing, strict=True):
        phase, left, step = times[0], times[1], times[2]
        p1, p2, kp_hip, kd_hip, kp_knee, kd_knee = (gains[i] for i in range(NU))
        reference = _reference_function(controller, side)
        now = reference(q1, v1, q_start, phase, left, p1, p2)
        before = reference(q0, v0, q_start, phase - step, left + h, p1, p2)
        rate = (now - before) / h
        hip_row, knee_row = (0, 1) if side == "r" else (3, 4)
        hip, knee = 3 + hip_row, 3 + knee_row
        pd[hip_row] = pd_torque(kp_hip, kd_hip, now[0], rate[0], q1[hip], v1[hip])
        pd[knee_row] = pd_torque(kp_knee, kd_knee, now[1], rate[1], q1[knee], v1[knee])
    tau = tau_open + ca.vertcat(*pd)
    outputs = [node_defect_function(model)(q0, v0, q1, v1, tau, belt, h)]
    if with_loads:
        outputs.append(_vertical_loads(model, q1, v1, belt))
    z = ca.vertcat(q0, v0, q1, v1, tau_open, *starts, gains)
    d = ca.vertcat(belt, *timing)
    return ca.Function(f"closed_loop_node_{''.join(sides) or 'open'}", [z, d],
                       [ca.vertcat(*outputs)])


def _vertical_loads(model: GaitModel, q, v, belt):
    """(right, left) vertical contact load (body weights): heel plus toe."""
    forces = model.contact_forces(q, v, belt)
    weight = model.mass_kg * GRAVITY_MPS2
    return ca.vertcat(forces[1, 0] + forces[1, 1], forces[1, 2] + forces[1, 3]) / weight


def _separable_rows(model: GaitModel, controller: SwingController, schedule: PhaseSchedule,
                    q, v, tau_open, gain_vector, belt_speed: np.ndarray, h: float,
                    with_loads: bool) -> SeparableRows:
    """The dynamics (18 (N − 1) rows, interval by interval) and, ``with_loads``, each leg's
    vertical load at every node (N rows right, then N left), as node functions: one per
    combination of swinging sides (:func:`_node_function`), one for the loads at node 0."""
    nodes = schedule.nodes
    belt_speed = np.asarray(belt_speed, float).ravel()
    defects = 2 * NQ  # per interval: kinematic and dynamic rows
    per_node = defects + 2 * with_loads
    dynamics_rows = defects * (nodes - 1)
    groups, targets = [], []
    sides_at = [tuple(side for side in ("r", "l") if schedule.swinging[side][k])
                for k in range(nodes)]
    for sides in sorted(set(sides_at[1:])):
        at = np.array([k for k in range(1, nodes) if sides_at[k] == sides])
        columns = at.tolist()
        before = (at - 1).tolist()
        inputs = [q[:, before], v[:, before], q[:, columns], v[:, columns], tau_open[:, columns]]
        inputs += [q[:, schedule.start[side][at].tolist()] for side in sides]
        data = [belt_speed[at][None, :]]
        for side in sides:
            data.append(np.vstack([schedule.progress[side][at], schedule.time_left_s[side][at],
                                   np.full(len(at), h) / _swing_duration_s(schedule, side, h)[at]]))
        if sides:
            inputs.append(ca.repmat(gain_vector, 1, len(at)))
        groups.append(NodeGroup(_node_function(model, controller, sides, with_loads, h),
                                ca.vertcat(*inputs), np.vstack(data)))
        row = np.arange(defects)[None, :] + defects * (at[:, None] - 1)
        if with_loads:
            loads = dynamics_rows + np.array([0, nodes])[None, :] + at[:, None]
            row = np.hstack([row, loads])
        targets.append(row.ravel())
    if with_loads:
        q_sx, v_sx, belt_sx = ca.SX.sym("q", NQ), ca.SX.sym("v", NQ), ca.SX.sym("belt")
        first = ca.Function("contact_loads", [ca.vertcat(q_sx, v_sx), belt_sx],
                            [_vertical_loads(model, q_sx, v_sx, belt_sx)])
        groups.append(NodeGroup(first, ca.vertcat(q[:, 0], v[:, 0]), belt_speed[:1, None]))
        targets.append(dynamics_rows + np.array([0, nodes]))
    target = np.concatenate(targets)
    rows = dynamics_rows + 2 * nodes * with_loads
    row_map = sparse.csc_matrix((np.ones(len(target)), (target, np.arange(len(target)))),
                                shape=(rows, len(target)))
    assert per_node * (nodes - 1) + 2 * with_loads == len(target) == rows
    return SeparableRows(groups, row_map)


def _swing_duration_s(schedule: PhaseSchedule, side: str, h: float) -> np.ndarray:
    """Duration T (s) of each node's swing on ``side`` (1 outside its swings)."""
    duration = np.ones(schedule.nodes)
    for swing in schedule.swings:
        if swing.side == side:
            duration[swing.start + 1:swing.end + 1] = (swing.end - swing.start) * h
    return duration


def _add_free_gains(variables: Variables, gain_bounds: dict[str, tuple[float, float]] | None,
                    gain_guess: Gains | None) -> None:
    """The gains as unknowns, within ``gain_bounds`` (the others at :data:`GAIN_BOUNDS`), from
    ``gain_guess`` (default :class:`Gains`)."""
    bounds = {**GAIN_BOUNDS, **(gain_bounds or {})}
    start = (gain_guess or Gains()).to_array()
    variables.add("gains", NU, 1, np.array([bounds[n][0] for n in GAIN_NAMES])[:, None],
                  np.array([bounds[n][1] for n in GAIN_NAMES])[:, None], start[:, None],
                  GAIN_SCALES[:, None])


def _open_loop_torques(blocks: dict, basis: np.ndarray | None, active: np.ndarray):
    """The open-loop torques (6 × N, N m): the ``tau_open`` block, or with knots (``basis``)
    their interpolation, zero where the PD drives the joint; kept in ``blocks``."""
    if basis is None:
        return blocks["tau_open"]
    interpolate = ca.DM(csc_matrix(basis))
    tau_open = ca.mtimes(blocks["tau_knots"], interpolate) * ca.DM(active.astype(float))
    blocks["tau_open"] = tau_open
    return tau_open


def build_closed_loop_problem(
    model: GaitModel,
    time_s: np.ndarray,
    belt_speed_mps: np.ndarray,
    schedule: PhaseSchedule,
    swing_path: SwingPath,
    objective: Callable[[dict], ca.MX | Sequence[ResidualTerm]],
    q_guess: np.ndarray,
    v_guess: np.ndarray,
    tau_guess: np.ndarray | None = None,
    gains: Gains | None = None,
    gain_guess: Gains | None = None,
    gain_bounds: dict[str, tuple[float, float]] | None = None,
    torque_bound_nm: float = OPEN_LOOP_TORQUE_BOUND_NM,
    stagewise: bool = False,
    contact_margin_bw: float | None = None,
    contact_threshold_bw: float = CONTACT_THRESHOLD_BW,
    torque_knot_interval: int | None = None,
    torque_knots_at_phase_changes: bool = False,
) -> ClosedLoopProblem:
    """Build the closed-loop NLP; ``gains=None`` makes the gains unknowns (identification).

    ``objective(blocks)`` receives the physical blocks ``q``, ``v``, ``tau_open`` (6 × N),
    ``tau`` (total), ``gains`` and returns the scalar objective, or a sequence of
    :class:`~pinid.collocation.ResidualTerm`: then the objective is their weighted sum of
    squares and the NLP carries the residuals (Gauss–Newton Hessians, standard errors). With
    ``contact_margin_bw`` each leg's vertical load is kept ``margin`` body weights above
    ``contact_threshold_bw`` at the schedule's contact nodes and as far below it elsewhere, so
    that events detected from the solution's contact forces reproduce the schedule exactly.

    ``torque_knot_interval`` (nodes): the open-loop torques are piecewise linear between knots
    every that many nodes (:func:`knot_basis`) instead of free at every node — fewer unknowns
    and no high-frequency content that could follow measurement noise. With
    ``torque_knots_at_phase_changes`` there are knots also on both sides of every toe-off and
    heel strike (:func:`phase_change_nodes`), so the torques may change slope where the
    contacts change: without them a closed loop may find no torques that follow the contact
    changes, and end at the solver's iteration limit.
    """
    nodes = len(time_s)
    h = float(time_s[1] - time_s[0])
    lengths = model.segment_lengths_m
    controller = SwingController(lengths["thigh"], lengths["shank"], model.leg_length_m,
                                 swing_path)
    q_low, q_high = joint_bounds(model.leg_length_m)
    active = schedule.torque_active()
    tau_guess = np.zeros((NU, nodes)) if tau_guess is None else np.where(active, tau_guess, 0.0)

    variables = Variables(nodes, stagewise=stagewise, symbol=ca.MX)
    variables.add("q", NQ, nodes, q_low[:, None], q_high[:, None], q_guess)
    variables.add("v", NQ, nodes, -VELOCITY_LIMIT_RADPS, VELOCITY_LIMIT_RADPS, v_guess)
    basis = _add_open_loop_torques(variables, active, tau_guess, torque_bound_nm,
                                   torque_knot_interval, torque_knots_at_phase_changes)
    free = gains is None
    if free:
        _add_free_gains(variables, gain_bounds, gain_guess)
    x, blocks, lbx, ubx, x0 = variables.build()
    q, v = blocks["q"], blocks["v"]
    tau_open = _open_loop_torques(blocks, basis, active)
    # Fixed gains are a parameter, not constants: the NLPs of starts that differ only in
    # their gains then have one structure and share one built solver (backends.cache).
    gain_parameter = None if free else ca.MX.sym("gains", NU)
    gain_vector = blocks["gains"] if free else gain_parameter
    pd, reference_rows = _swing_pd_torques(schedule, controller, q, v, gain_vector, h)
    tau = tau_open + pd
    blocks = {**blocks, "tau": tau, "gains": gain_vector}
    value = objective(blocks)
    least_squares = LeastSquares.of(value) if isinstance(value, list | tuple) else None
    f = least_squares.f if least_squares is not None else value
    with_loads = contact_margin_bw is not None
    separable = _separable_rows(model, controller, schedule, q, v, tau_open, gain_vector,
                                belt_speed_mps, h, with_loads)
    dynamics = 2 * NQ * (nodes - 1)
    g, lbg, ubg = [separable.expression()], [np.zeros(dynamics)], [np.zeros(dynamics)]
    if with_loads:
        lower, upper = _contact_bounds(schedule, contact_margin_bw, contact_threshold_bw)
        lbg, ubg = lbg + lower, ubg + upper
    parameters = {} if free else {"p": gain_parameter, "p_value": gains.to_array()}
    nlp = NLP(x=x, f=f, g=ca.vertcat(*g), lbx=lbx, ubx=ubx, x0=x0, lbg=np.concatenate(lbg),
              ubg=np.concatenate(ubg), name="closed_loop", separable=separable,
              residuals=least_squares.residuals if least_squares is not None else None,
              **parameters)

    def of_x(name: str, expression) -> ca.Function:
        """x_raw → ``expression``, with fixed gains put in."""
        if free:
            return ca.Function(name, [x], [expression])
        inner = ca.Function(name, [x, gain_parameter], [expression])
        return ca.Function(name, [x], [inner(x, ca.DM(gains.to_array()))])

    return ClosedLoopProblem(nlp, variables, of_x("torque", tau),
                             of_x("reference", reference_rows), free,
                             of_x("open_loop_torque", tau_open), least_squares)
