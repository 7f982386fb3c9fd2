"""Synthetic perturbed-walking trials whose true controller gains are known (DESIGN.md, Data).

1. a periodic gait at the mean belt speed (:mod:`pinid.periodic`);
2. the closed loop (:mod:`pinid.closed_loop`) with chosen true gains, driven by a random,
   band-limited belt-speed profile, solved by collocation to stay close to the periodic gait —
   a dynamically consistent motion produced by known gains;
3. joint-angle noise, and gait events detected from the contact forces.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.signal import butter, sosfiltfilt

from backends import get_backend

from .anthropometry import Participant
from .closed_loop import TORQUE_KNOT_INTERVAL, build_closed_loop_problem, masked_torque_rate
from .controller import Gains
from .conventions import GRAVITY_MPS2
from .errors import InputError, PinidError, check_number
from .events import gait_events
from .model import GaitModel
from .periodic import PeriodicGait, mirror, periodic_gait, periodic_trial
from .phases import phase_schedule
from .swing_path import SwingPathFit, fit_swing_path, measured_swings
from .trial import Trial

NODES_PER_SECOND = 50
DEFAULT_NOISE_DEG = 0.5
DEFAULT_BELT_STD_MPS = 0.1
DEFAULT_BELT_CUTOFF_HZ = 1.0
MAX_PHASE_PASSES = 3
CONTACT_MARGIN_BW = 0.01
TORQUE_RATE_WEIGHT = 1.0
"""Weight of the open-loop torque-rate penalty ((kN m/s)² per node, against deg² of tracking
the periodic gait): the synthetic walker's open-loop (muscle) torques are smooth."""
TRUE_GAINS = Gains(P1=0.7, P2=0.85, Kp_hip=1200.0, Kd_hip=150.0, Kp_knee=800.0, Kd_knee=120.0)


def belt_speed_profile(time_s: np.ndarray, mean_mps: float, std_mps: float = DEFAULT_BELT_STD_MPS,
                       cutoff_hz: float = DEFAULT_BELT_CUTOFF_HZ, seed: int = 0) -> np.ndarray:
    """Random belt speed (m/s): white noise low-passed at ``cutoff_hz``, scaled to ``std_mps``.

    The first and last half second ramp in and out, so the trial starts and ends at the mean.
    """
    rng = np.random.default_rng(seed)
    rate = 1.0 / (time_s[1] - time_s[0])
    noise = rng.standard_normal(len(time_s) + 200)
    sos = butter(2, cutoff_hz, fs=rate, output="sos")
    smooth = sosfiltfilt(sos, noise)[100:-100]
    ramp = np.clip(np.minimum(time_s - time_s[0], time_s[-1] - time_s) / 0.5, 0.0, 1.0)
    shaped = smooth * ramp
    if std_mps > 0:
        shaped *= std_mps / np.std(shaped)
    return mean_mps + shaped


def _resample_periodic(gait: PeriodicGait, time_s: np.ndarray):
    """q, v, τ, GRF of the repeated periodic gait at ``time_s`` (linear interpolation)."""
    half = gait.half_cycle_s
    cycle_t = np.concatenate([gait.time_s, gait.time_s[1:] + half])

    def full(a, b):
        return np.hstack([a, b[:, 1:]])

    def swap_sides(x):
        return np.vstack([x[3:6], x[0:3]]) if x.shape[0] == 6 else x[[4, 5, 6, 7, 0, 1, 2, 3]]

    series = {
        "q": full(gait.q, mirror(gait.q)),
        "v": full(gait.v, mirror(gait.v)),
        "tau": full(gait.tau, swap_sides(gait.tau)),
        "grf": full(gait.grf, swap_sides(gait.grf)),
    }
    phase = np.mod(time_s - time_s[0], 2 * half)
    return {k: np.vstack([np.interp(phase, cycle_t, row) for row in s]) for k, s in series.items()}


@dataclass
class SyntheticTrial:
    """A synthetic trial and how it was made."""

    trial: Trial
    periodic: PeriodicGait
    swing_fit: SwingPathFit
    solve_status: str
    iterations: int
    wall_time_s: float


def make_synthetic_trial(
    model: GaitModel,
    participant: Participant,
    belt_speed_mps: float = 1.2,
    duration_s: float = 10.0,
    gains: Gains = TRUE_GAINS,
    noise_deg: float = DEFAULT_NOISE_DEG,
    belt_std_mps: float = DEFAULT_BELT_STD_MPS,
    seed: int = 1,
    backend="ipopt",
    progress: bool = False,
    periodic: PeriodicGait | None = None,
    torque_rate_weight: float = TORQUE_RATE_WEIGHT,
    torque_knot_interval: int | None = TORQUE_KNOT_INTERVAL,
) -> SyntheticTrial:
    """A perturbed trial made by the closed loop with ``gains`` (see the module docstring).

    The open-loop torques are piecewise linear with knots every ``torque_knot_interval`` nodes
    (None: free at every node), smoothed further by ``torque_rate_weight``.
    """
    speed = check_number("belt_speed_mps", belt_speed_mps, 0.5, 2.0, "m/s")
    duration = check_number("duration_s", duration_s, 1.0, 120.0, "s")
    noise = check_number("noise_deg", noise_deg, 0.0, 10.0, "deg")
    check_number("belt_std_mps", belt_std_mps, 0.0, 0.5, "m/s")
    check_number("torque_rate_weight", torque_rate_weight, 0.0, 1e6, "per (kN m/s)²")
    if seed < 0:
        raise InputError("seed", f"{seed} is negative", "a non-negative integer")
    start = time.perf_counter()
    say = print if progress else (lambda *a, **k: None)
    if periodic is None:
        say(f"[1/3] periodic gait at {speed:.2f} m/s (predictive simulation)")
        periodic = periodic_gait(model, speed, progress=progress)
    nominal_trial = periodic_trial(model, periodic, participant, cycles=3)
    lengths = model.segment_lengths_m
    swing_fit = fit_swing_path(measured_swings(nominal_trial, lengths["thigh"], lengths["shank"]),
                               model.leg_length_m)

    nodes = int(round(duration * NODES_PER_SECOND)) + 1
    time_s = np.linspace(0.0, duration, nodes)
    nominal = _resample_periodic(periodic, time_s)
    weight = model.mass_kg * GRAVITY_MPS2
    schedule = phase_schedule(time_s, gait_events(time_s, nominal["grf"], weight))
    belt = belt_speed_profile(time_s, speed, belt_std_mps, seed=seed)

    angle_rows = [2, 3, 4, 5, 6, 7, 8]
    target = ca.DM(nominal["q"])

    def objective_for(schedule):
        active = schedule.torque_active()

        def objective(blocks):
            q, tau_open = blocks["q"], blocks["tau_open"]
            angles = ca.sumsqr((q[angle_rows, :] - target[angle_rows, :]) * (180 / np.pi))
            pelvis = ca.sumsqr((q[0:2, :] - target[0:2, :]) * 100.0)  # cm
            smooth = torque_rate_weight * ca.sumsqr(
                masked_torque_rate(tau_open, active, NODES_PER_SECOND))
            return (angles + pelvis + 1e-4 * ca.sumsqr(tau_open) + smooth) / nodes

        return objective

    say(f"[2/3] closed loop with true gains, {duration:.0f} s, {nodes} nodes")
    # The stored motion must satisfy the dynamics to well below 1e-6 N m at every node; rows are
    # scaled by body weight, so ask for a scaled violation of 1e-10 (≈ 1e-7 N).
    # IPOPT solves it on the MX graph, as when the synthetic trials' numbers were measured:
    # expanded to SX (the backend's default) the same NLP takes another floating-point path,
    # and S1's 10-s trial moved to a neighbouring solution whose toe leaves the ground a node
    # later. The trials are the reference data of every identification check, so kept stable.
    if isinstance(backend, str):
        options = {"expand": False} if backend == "ipopt" else {}
        solver = get_backend(backend, constr_viol_tol=1e-10, **options)
    else:
        solver = backend
    guess = (nominal["q"], nominal["v"], nominal["tau"])
    iterations = 0
    # Phases are fixed from gait events, and the stored events are detected from the motion's
    # own contact forces. Contact constraints (load above/below the detection threshold by a
    # margin at contact/swing nodes) make the detected events reproduce the phases that produced
    # the motion; a second pass is a safety net.
    for _ in range(MAX_PHASE_PASSES):
        problem = build_closed_loop_problem(model, time_s, belt, schedule, swing_fit.path,
                                            objective_for(schedule), *guess, gains=gains,
                                            contact_margin_bw=CONTACT_MARGIN_BW,
                                            torque_knot_interval=torque_knot_interval)
        result = solver.solve(problem.nlp)
        iterations += result.iterations
        if not result.converged:
            raise PinidError(f"synthetic trial did not converge ({result.status.value}: "
                             f"{result.message})")
        values = problem.unpack(result.x)
        q, v, tau = values["q"], values["v"], values["tau_total"]
        grf = np.column_stack([np.array(model.contact_forces(q[:, k], v[:, k], belt[k])).ravel(
            order="F") for k in range(nodes)])
        events = gait_events(time_s, grf, weight)
        detected = phase_schedule(time_s, events)
        if detected.swings == schedule.swings:
            break
        say(f"      phases moved ({len(detected.swings)} swings); re-solving with them")
        schedule, guess = detected, (q, v, values["tau_open"])
    else:
        raise PinidError("synthetic trial: gait phases did not settle in "
                         f"{MAX_PHASE_PASSES} passes")

    say("[3/3] measurement noise and gait events")
    rng = np.random.default_rng(seed + 1_000_003)
    measured = q.T.copy()
    measured[:, 2:] += rng.normal(0.0, np.radians(noise), measured[:, 2:].shape)
    truth = {
        "kind": "synthetic perturbed trial (closed loop with known gains)",
        "gains": gains.to_dict(),
        "noise_deg": noise,
        "seed": seed,
        "belt_speed_mean_mps": speed,
        "belt_speed_std_mps": float(np.std(belt)),
        "swing_path": swing_fit.path.to_dict(),
        "torque_rate_weight": torque_rate_weight,
        "torque_knot_interval": torque_knot_interval,
        "q": q.T, "v": v.T, "tau": tau.T,
        "grf": {"time_s": time_s, "forces": grf.T},
        "contact": model.contact.to_dict() if model.contact else None,
        "solver": {"status": result.status.value, "iterations": iterations,
                   "wall_time_s": result.wall_time_s},
    }
    trial = Trial(participant, time_s, belt, measured, events, truth=truth,
                  name=f"{participant.name}_synthetic_{speed:.1f}")
    return SyntheticTrial(trial, periodic, swing_fit, result.status.value, iterations,
                          time.perf_counter() - start)
