"""Periodic walking at a belt speed by predictive simulation (minimum effort, symmetric).

Half a gait cycle on a backward-Euler grid; the right leg at the end equals the left leg at the
start (and vice versa), pelvis height, trunk and all velocities likewise, pelvis x returns to
its start (walking in place on the treadmill: average speed zero in the treadmill frame). The
half-cycle duration is fixed from the typical cadence at the speed (or left free on request).
Objective: mean squared joint torque plus small acceleration, GRF-rate and foot-slip penalties;
optionally (``tracking_weight`` > 0, off by default) a term pulling the leg angles towards
Winter's normal-gait averages (:func:`winter_tracking_target`), and optionally
(``stance_percent``, off by default) contact-phase constraints that fix the stance duration
(:func:`stance_schedule`).
The start is a sinusoidal guess; higher speeds are reached by continuation, each solve
warm-starting the next, and compared with one solve straight from the guess (the lower-effort
converged gait is kept).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from backends import NLP, get_backend

from .collocation import Variables, backward_euler_defects
from .conventions import GRAVITY_MPS2
from .errors import InputError, PinidError, check_number
from .events import CONTACT_THRESHOLD_BW, gait_events
from .limits import EFFORT_LIMIT_NM, VELOCITY_LIMIT_RADPS, joint_bounds
from .model import NQ, NU, GaitModel
from .reference import winter_normal
from .trial import Trial

TORQUE_SCALE_NM = 100.0
ACCELERATION_WEIGHT = 0.01
FORCE_RATE_WEIGHT = 0.3
SLIP_WEIGHT = 10.0
STANCE_MARGIN_BW = 0.01
"""Margin (body weights) of the stance constraints around the events' contact threshold."""


def typical_cadence_steps_per_min(speed_mps: float) -> float:
    """Typical treadmill cadence of adults (steps/min): 71 + 31·v, 96–121 over 0.8–1.6 m/s."""
    return 71.0 + 31.0 * speed_mps


def mirror(x: np.ndarray) -> np.ndarray:
    """Swap right and left legs of q or v (rows 3–5 ↔ 6–8); works on (9,) or (9, n)."""
    y = np.array(x, copy=True)
    y[3:6], y[6:9] = x[6:9], x[3:6]
    return y


def _mirror_symbolic(x):
    return ca.vertcat(x[0:3], x[6:9], x[3:6])


@dataclass
class PeriodicGait:
    """A half gait cycle: time (s), q, v (9 × N), τ (6 × N, N m), forces (8 × N, N)."""

    belt_speed_mps: float
    time_s: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    grf: np.ndarray
    status: str
    iterations: int
    wall_time_s: float
    info: dict = field(default_factory=dict)

    @property
    def half_cycle_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def cadence_steps_per_min(self) -> float:
        return 60.0 / self.half_cycle_s

    @property
    def step_length_m(self) -> float:
        """Belt travel during one step (m)."""
        return self.belt_speed_mps * self.half_cycle_s

    def peak_vertical_grf_bw(self, weight_n: float) -> float:
        """Largest vertical force of one foot (body weights)."""
        right = self.grf[1] + self.grf[3]
        left = self.grf[5] + self.grf[7]
        return float(max(right.max(), left.max()) / weight_n)


def winter_tracking_target(nodes: int) -> np.ndarray:
    """Winter's hip, knee and ankle angles (rad, pinid's signs) at the half cycle's ``nodes``
    (6 × nodes, rows r_hip … l_ankle), time-scaled to the gait's cycle: node 0 is right heel
    strike, the half cycle spans 0–50 % of the stride, the left leg is half a stride later."""
    reference, percent = winter_normal(), np.linspace(0.0, 50.0, nodes)
    return np.radians(np.vstack([reference.at(percent), reference.at(percent + 50.0)]))


def stance_schedule(nodes: int, stance_percent: float) -> tuple[np.ndarray, np.ndarray]:
    """Which nodes of the half cycle have the right and the left leg loaded (+1), unloaded
    (−1) or free (0), for right heel strike at node 0 and toe-off at ``stance_percent`` of the
    stride (the left leg's toe-off at ``stance_percent`` − 50 % of it, inside the half cycle).

    The right leg is loaded after node 0; the left one up to its toe-off and unloaded after
    it until its heel strike at the last node. Nodes at an event are free, so the stance the
    events detect is within two nodes' time of ``stance_percent``.
    """
    percent = np.linspace(0.0, 50.0, nodes)
    double = stance_percent - 50.0
    right = np.where(np.arange(nodes) > 0, 1, 0)
    left = np.where(percent < double, 1, np.where(percent > double, -1, 0))
    left[-1] = 0
    return right, left


def _stance_constraints(model: GaitModel, q, v, belt, stance_percent: float):
    """(g, lbg, ubg) holding each leg's vertical load (body weights) above the events'
    threshold + margin where :func:`stance_schedule` loads it and below threshold − margin
    where it unloads it."""
    nodes = q.shape[1]
    forces = model.contact_forces.map(nodes, "serial")(q, v, belt)
    vertical = ca.reshape(forces[1, :], 4, nodes) / (model.mass_kg * GRAVITY_MPS2)
    rows, lower, upper = [], [], []
    for leg, schedule in zip((slice(0, 2), slice(2, 4)), stance_schedule(nodes, stance_percent),
                             strict=True):
        for k in np.nonzero(schedule)[0]:
            rows.append(ca.sum1(vertical[leg, int(k)]))
            if schedule[k] > 0:
                lower.append(CONTACT_THRESHOLD_BW + STANCE_MARGIN_BW)
                upper.append(np.inf)
            else:
                lower.append(-np.inf)
                upper.append(CONTACT_THRESHOLD_BW - STANCE_MARGIN_BW)
    return ca.vertcat(*rows), np.array(lower), np.array(upper)


def _penalties(model: GaitModel, q, v, belt, h, weights: tuple[float, float, float]):
    """Acceleration, vertical-force-rate and foot-slip penalties (``weights`` in that order)."""
    acceleration_weight, force_rate_weight, slip_weight = weights
    nodes = q.shape[1]
    # A small acceleration penalty keeps heel strikes soft (no impact spikes on the stiff
    # contact model) without changing the character of the minimum-effort gait.
    acceleration = (v[:, 1:] - v[:, :-1]) / h
    smoothness = acceleration_weight * ca.sumsqr(acceleration / GRAVITY_MPS2) / (nodes - 1)
    # Penalising the rate of change of the vertical contact forces (in body weights per 0.1 s)
    # keeps heel strikes from producing impact spikes on the stiff contact model.
    weight = model.mass_kg * GRAVITY_MPS2
    points = 4
    forces = model.contact_forces.map(nodes, "serial")(q, v, belt)  # 2 × (4 N), node-major
    vertical = ca.reshape(forces[1, :], points, nodes)
    vertical_rate = (vertical[:, 1:] - vertical[:, :-1]) / h * (0.1 / weight)
    smoothness = smoothness + force_rate_weight * ca.sumsqr(vertical_rate) / (nodes - 1)
    # Power dissipated by sliding feet (body weight × m/s): without it the optimiser drags the
    # swing foot lightly along the belt instead of lifting it.
    _, velocities = model.contact_kinematics.map(nodes, "serial")(q, v)
    slip = ca.reshape(velocities[0, :], points, nodes) + ca.repmat(belt, points, 1)
    friction = ca.reshape(forces[0, :], points, nodes)
    sliding = -ca.sum1(ca.sum2(friction * slip)) / (nodes * weight)
    return smoothness + slip_weight * sliding


def _sinusoid_guess(model: GaitModel, nodes: int, half_cycle_s: float, speed: float):
    t = np.linspace(0.0, half_cycle_s, nodes)
    s = t / (2 * half_cycle_s)  # phase of the full cycle, right heel strike at 0
    leg = model.leg_length_m
    amplitude = 0.15 + 0.15 * min(speed / 1.6, 1.0)
    q = np.zeros((NQ, nodes))

    def leg_angles(phase):
        hip = amplitude * np.cos(2 * np.pi * phase) + 0.1
        knee = 0.1 + 0.7 * np.exp(-(((phase - 0.75 + 0.5) % 1.0 - 0.5) / 0.1) ** 2)
        ankle = 0.05 * np.sin(2 * np.pi * phase)
        return hip, knee, ankle

    q[3:6] = leg_angles(s)
    q[6:9] = leg_angles(s + 0.5)
    q[1] = leg * math.cos(amplitude) + 0.01
    q[0] = 0.0
    v = np.gradient(q, t, axis=1)
    return t, q, v


def solve_periodic_gait(
    model: GaitModel,
    belt_speed_mps: float,
    nodes: int = 50,
    guess: PeriodicGait | None = None,
    backend="ipopt",
    half_cycle_s: float | None = -1.0,
    acceleration_weight: float = ACCELERATION_WEIGHT,
    force_rate_weight: float = FORCE_RATE_WEIGHT,
    slip_weight: float = SLIP_WEIGHT,
    tracking_weight: float = 0.0,
    stance_percent: float | None = None,
) -> PeriodicGait:
    """Solve one periodic-gait NLP at ``belt_speed_mps``; warm-started from ``guess`` if given.

    ``half_cycle_s``: step duration (s); the default (−1) fixes it from the typical cadence at
    this speed (:func:`typical_cadence_steps_per_min`), ``None`` leaves it free in 0.3–0.8 s.
    ``tracking_weight`` (per rad²): weight of the mean over nodes of the squared differences
    of the six leg angles from :func:`winter_tracking_target` (0: no tracking term).
    ``stance_percent`` (% of the stride, 51–75): each leg's stance duration, held by the
    contact-phase constraints of :func:`stance_schedule` (None: free).
    """
    speed = check_number("belt_speed_mps", belt_speed_mps, 0.0, 3.0, "m/s")
    tracking_weight = check_number("tracking_weight", tracking_weight, 0.0, 1e6, "per rad²")
    if stance_percent is not None:
        stance_percent = check_number("stance_percent", stance_percent, 51.0, 75.0, "%")
    if not 10 <= nodes <= 400:
        raise InputError("nodes", f"{nodes} is out of range", "10 to 400")
    if half_cycle_s is not None and half_cycle_s < 0:
        half_cycle_s = 60.0 / typical_cadence_steps_per_min(speed)
    bounds = (0.3, 0.8) if half_cycle_s is None else (half_cycle_s, half_cycle_s)
    if guess is None:
        duration0 = half_cycle_s or 0.55
        t0, q0, v0 = _sinusoid_guess(model, nodes, duration0, speed)
        tau0 = np.zeros((NU, nodes))
    else:
        q0, v0, tau0 = guess.q, guess.v * guess.half_cycle_s / (half_cycle_s or
                                                                   guess.half_cycle_s), guess.tau
        duration0 = half_cycle_s or guess.half_cycle_s
    q_low, q_high = joint_bounds(model.leg_length_m)
    variables = Variables(nodes)
    variables.add("q", NQ, nodes, q_low[:, None], q_high[:, None], q0)
    variables.add("v", NQ, nodes, -VELOCITY_LIMIT_RADPS, VELOCITY_LIMIT_RADPS, v0)
    variables.add("tau", NU, nodes, -EFFORT_LIMIT_NM, EFFORT_LIMIT_NM, tau0, TORQUE_SCALE_NM)
    variables.add("duration", 1, 1, *bounds, duration0)
    x, blocks, lbx, ubx, x_start = variables.build()
    q, v, tau, duration = blocks["q"], blocks["v"], blocks["tau"], blocks["duration"]
    h = duration / (nodes - 1)
    belt = ca.DM.ones(1, nodes) * speed
    defects = backward_euler_defects(model, q, v, tau, belt, h)
    symmetry = ca.vertcat(q[1:, -1] - _mirror_symbolic(q[:, 0])[1:],
                          q[0, -1] - q[0, 0],
                          v[:, -1] - _mirror_symbolic(v[:, 0]))
    anchor = q[0, 0]  # fixes the treadmill-frame translation
    g = ca.vertcat(defects, symmetry, anchor)
    effort = ca.sumsqr(tau[:, 1:] / TORQUE_SCALE_NM) / (nodes - 1)
    smoothness = _penalties(model, q, v, belt, h,
                            (acceleration_weight, force_rate_weight, slip_weight))
    objective = effort + smoothness
    if tracking_weight > 0:
        target = ca.DM(winter_tracking_target(nodes))
        objective = objective + tracking_weight * ca.sumsqr(q[3:9, :] - target) / nodes
    lbg = ubg = np.zeros(g.shape[0])
    if stance_percent is not None:
        stance, low, high = _stance_constraints(model, q, v, belt, stance_percent)
        g, lbg, ubg = ca.vertcat(g, stance), np.concatenate([lbg, low]), np.concatenate([ubg, high])
    nlp = NLP(x=x, f=objective, g=g, lbx=lbx, ubx=ubx, x0=x_start, lbg=lbg, ubg=ubg,
              name="periodic_gait")
    solver = get_backend(backend) if isinstance(backend, str) else backend
    result = solver.solve(nlp)
    values = variables.unpack(result.x)
    half = float(values["duration"][0, 0])
    time_s = np.linspace(0.0, half, nodes)
    grf = np.column_stack([np.array(model.contact_forces(values["q"][:, k], values["v"][:, k],
                                                         speed)).ravel(order="F")
                           for k in range(nodes)])
    return PeriodicGait(speed, time_s, values["q"], values["v"], values["tau"], grf,
                        result.status.value, result.iterations, result.wall_time_s,
                        {"objective": result.objective, "message": result.message,
                         "constraint_violation": result.constraint_violation,
                         "effort": float(np.sum((values["tau"][:, 1:] / TORQUE_SCALE_NM) ** 2)
                                         / (nodes - 1))})


def periodic_gait(
    model: GaitModel,
    belt_speed_mps: float,
    nodes: int = 50,
    continuation_steps: int = 4,
    backend="ipopt",
    progress: bool = False,
    direct_start: bool = True,
    tracking_weight: float = 0.0,
    stance_percent: float | None = None,
) -> PeriodicGait:
    """Periodic gait at ``belt_speed_mps`` by continuation from slow walking.

    With ``direct_start`` the gait is also solved once from the sinusoidal guess at the target
    speed, and the converged solve of lower objective is kept: the continuation alone leads
    some bodies into a crouched toe-walk on the ankle's plantarflexion limit, at more effort
    than the heel-to-toe gait the direct solve finds. ``info["start"]`` says which start won.
    ``tracking_weight`` and ``stance_percent`` go to every solve
    (:func:`solve_periodic_gait`). Raises
    :class:`PinidError` if neither converges.
    """
    speeds = np.linspace(0.4, belt_speed_mps, continuation_steps) if belt_speed_mps > 0.4 \
        else [belt_speed_mps]
    gait, start = None, time.perf_counter()

    def report(label, solved):
        if progress:
            print(f"  periodic gait {label} {solved.belt_speed_mps:.2f} m/s: {solved.status}, "
                  f"{solved.iterations} it, {solved.wall_time_s:.1f} s, objective "
                  f"{solved.info['objective']:.4f}, cadence {solved.cadence_steps_per_min:.0f}/min")

    for speed in speeds:
        gait = solve_periodic_gait(model, float(speed), nodes, gait, backend,
                                   tracking_weight=tracking_weight,
                                   stance_percent=stance_percent)
        report("(continuation)", gait)
    gait.info["start"] = "continuation"
    if direct_start and len(speeds) > 1:
        direct = solve_periodic_gait(model, float(belt_speed_mps), nodes, None, backend,
                                     tracking_weight=tracking_weight,
                                     stance_percent=stance_percent)
        report("(direct)", direct)
        direct.info["start"] = "direct"
        candidates = [g for g in (gait, direct) if g.status == "converged"] or [gait]
        gait = min(candidates, key=lambda g: g.info["objective"])
    if gait.status != "converged":
        raise PinidError(f"periodic gait at {belt_speed_mps} m/s did not converge "
                         f"({gait.status}: {gait.info['message']})")
    gait.info["total_wall_time_s"] = time.perf_counter() - start
    return gait


def periodic_trial(model: GaitModel, gait: PeriodicGait, participant, cycles: int = 5) -> Trial:
    """A steady walking trial made of ``cycles`` full gait cycles of a periodic gait.

    Half cycles alternate with their mirror image; the truth records the source gait.
    """
    q_parts, v_parts, grf_parts, times = [], [], [], []
    half = gait.half_cycle_s
    nodes = gait.q.shape[1]
    for k in range(2 * cycles):
        q = gait.q if k % 2 == 0 else mirror(gait.q)
        v = gait.v if k % 2 == 0 else mirror(gait.v)
        grf = gait.grf if k % 2 == 0 else gait.grf[[4, 5, 6, 7, 0, 1, 2, 3]]
        keep = slice(0 if k == 0 else 1, nodes)  # the last node of a half equals the next first
        q_parts.append(q[:, keep])
        v_parts.append(v[:, keep])
        grf_parts.append(grf[:, keep])
        times.append(gait.time_s[keep] + k * half)
    time_s = np.concatenate(times)
    q, grf = np.hstack(q_parts), np.hstack(grf_parts)
    events = gait_events(time_s, grf, model.mass_kg * GRAVITY_MPS2)
    belt = np.full(time_s.shape, gait.belt_speed_mps)
    truth = {"kind": "periodic gait (predictive simulation, minimum effort)",
             "belt_speed_mps": gait.belt_speed_mps, "half_cycle_s": half,
             "grf": {"time_s": time_s, "forces": grf.T}}
    return Trial(participant, time_s, belt, q.T, events, truth=truth,
                 name=f"{participant.name}_periodic_{gait.belt_speed_mps:.1f}")
