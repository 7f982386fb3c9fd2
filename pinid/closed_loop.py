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
from scipy.sparse import csc_matrix

from backends import NLP

from .collocation import LeastSquares, ResidualTerm, Variables, backward_euler_defects
from .controller import SwingController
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
        # Swing duration T of each node's swing, and the swing phase one node earlier (h / T
        # before).
        duration = np.zeros(nodes)
        for swing in schedule.swings:
            if swing.side == side:
                duration[swing.start + 1:swing.end + 1] = (swing.end - swing.start) * h
        step = np.where(swinging, h / np.where(duration > 0, duration, 1.0), 0.0)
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


def _contact_rows(model: GaitModel, schedule: PhaseSchedule, q, v, belt,
                  margin_bw: float, threshold_bw: float):
    """(rows, lower, upper): each leg's vertical load (body weights) at least ``margin_bw``
    above ``threshold_bw`` at the schedule's contact nodes and as far below it elsewhere."""
    nodes = schedule.nodes
    weight = model.mass_kg * GRAVITY_MPS2
    forces = model.contact_forces.map(nodes, "serial")(q, v, belt)  # 2 × 4N, node-major
    vertical = ca.reshape(forces[1, :], 4, nodes) / weight
    g, lbg, ubg = [], [], []
    for side, (heel, toe) in (("r", (0, 1)), ("l", (2, 3))):
        load = (vertical[heel, :] + vertical[toe, :]).T
        on = schedule.contact[side]
        g.append(load)
        lbg.append(np.where(on, threshold_bw + margin_bw, -np.inf))
        ubg.append(np.where(on, np.inf, threshold_bw - margin_bw))
    return g, lbg, ubg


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
    contacts change (measured: M5's 6-s synthetic closed loop at 1.2 m/s ends at IPOPT's
    iteration limit without them and converges in 50 iterations with them).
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
        bounds = {**GAIN_BOUNDS, **(gain_bounds or {})}
        start = (gain_guess or Gains()).to_array()
        variables.add("gains", NU, 1, np.array([bounds[n][0] for n in GAIN_NAMES])[:, None],
                      np.array([bounds[n][1] for n in GAIN_NAMES])[:, None], start[:, None],
                      GAIN_SCALES[:, None])
    x, blocks, lbx, ubx, x0 = variables.build()
    q, v = blocks["q"], blocks["v"]
    if basis is None:
        tau_open = blocks["tau_open"]
    else:
        interpolate = ca.DM(csc_matrix(basis))
        tau_open = ca.mtimes(blocks["tau_knots"], interpolate) * ca.DM(active.astype(float))
        blocks["tau_open"] = tau_open
    # Fixed gains are a parameter, not constants: the NLPs of starts that differ only in
    # their gains then have one structure and share one built solver (backends.cache).
    gain_parameter = None if free else ca.MX.sym("gains", NU)
    gain_vector = blocks["gains"] if free else gain_parameter
    pd, reference_rows = _swing_pd_torques(schedule, controller, q, v, gain_vector, h)
    tau = tau_open + pd
    belt = ca.DM(np.asarray(belt_speed_mps, float)).T
    defects = backward_euler_defects(model, q, v, tau, belt, h)
    blocks = {**blocks, "tau": tau, "gains": gain_vector}
    value = objective(blocks)
    least_squares = LeastSquares.of(value) if isinstance(value, list | tuple) else None
    f = least_squares.f if least_squares is not None else value
    g, lbg, ubg = [defects], [np.zeros(defects.shape[0])], [np.zeros(defects.shape[0])]
    if contact_margin_bw is not None:
        rows, lower, upper = _contact_rows(model, schedule, q, v, belt, contact_margin_bw,
                                           contact_threshold_bw)
        g, lbg, ubg = g + rows, lbg + lower, ubg + upper
    parameters = {} if free else {"p": gain_parameter, "p_value": gains.to_array()}
    nlp = NLP(x=x, f=f, g=ca.vertcat(*g), lbx=lbx, ubx=ubx, x0=x0, lbg=np.concatenate(lbg),
              ubg=np.concatenate(ubg), name="closed_loop",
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
