"""Synthetic perturbed-walking trials whose true controller gains are known.

1. a periodic gait at the mean belt speed (:mod:`pinid.periodic`);
2. the closed loop (:mod:`pinid.closed_loop`) with chosen true gains, driven by a random,
   band-limited belt-speed profile, solved by collocation to stay close to the periodic gait —
   a dynamically consistent motion produced by known gains;
3. joint-angle noise, and gait events detected from the contact forces.

By default the truth lies inside the identification's model class (Winter's body, pinid's contact
model, knotted open-loop torques, white noise). ``body_spread``, the contact parameters,
``torque_knot_interval=None`` and ``noise_correlation_s`` each move it out (the walker:
:func:`walker_model`); the trial's participant stays the nominal one.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from backends import Backend, get_backend

from .anthropometry import BODY_QUANTITIES, SEGMENTS, Participant
from .closed_loop import (
    IPOPT_OPTIONS,
    build_closed_loop_problem,
    check_closed_loop_backend,
    masked_torque_rate,
)
from .contact import ContactParameters
from .conventions import GRAVITY_MPS2
from .errors import InputError, PinidError, check_number
from .events import gait_events
from .gains import Gains, check_true_gains
from .model import GaitModel
from .periodic import PeriodicGait, mirror, periodic_gait, periodic_trial
from .phases import phase_schedule
from .settings import setting
from .swing_path import SwingPathFit, fit_swing_path, measured_swings
from .trial import Trial

TRUE_GAINS = Gains(P1=0.7, P2=0.85, Kp_hip=1200.0, Kd_hip=150.0, Kp_knee=800.0, Kd_knee=120.0)
"""The synthetic trials' default true gains."""


BODY_SPREAD_MAX = 0.3
"""Largest ``body_spread``: factors within 0.7 to 1.3."""


@dataclass(frozen=True)
class SyntheticSettings:
    """How a synthetic trial is made; the single source of :func:`make_synthetic_trial`'s
    defaults (and of ``pinid synth``'s)."""

    belt_speed_mps: float = setting(1.2,
        "mean belt speed (m/s)")
    duration_s: float = setting(10.0,
        "trial duration (s)")
    gains: Gains = setting(TRUE_GAINS,
        "true controller gains: P1, P2 above 0 and every gain within the identification's "
        "widest bounds (check_true_gains)")
    noise_deg: float = setting(0.5,
        "white noise added to the measured joint angles (deg)")
    belt_std_mps: float = setting(0.1,
        "standard deviation of the belt-speed perturbation (m/s)")
    belt_cutoff_hz: float = setting(1.0,
        "low-pass cutoff of the belt-speed perturbation (Hz)")
    seed: int = setting(1,
        "random seed (belt profile, noise)")
    torque_rate_weight: float = setting(1.0,
        "weight of the open-loop torque-rate penalty ((kN m/s)² per node, against deg² "
        "of tracking the periodic gait): the walker's muscle torques are smooth")
    torque_knot_interval: int | None = setting(5,
        "open-loop torques piecewise linear with knots this many nodes apart (None: "
        "free at every node); the identification's default too")
    torque_knots_at_phase_changes: bool = setting(True,
        "with knotted torques, knots also on both sides of every toe-off and heel strike "
        "(the identification's default too; without them a closed loop may not converge)")
    contact_margin_bw: float = setting(0.01,
        "margin (body weights) of the contact-phase constraints, so that the events "
        "detected from the motion's forces reproduce its phases")
    nodes_per_second: int = setting(50,
        "sample rate (Hz)")
    max_phase_passes: int = setting(3,
        "solves with the phases detected from the previous one before giving up")
    body_spread: float = setting(0.0,
        "relative spread of the walker's body around Winter's table: each segment's length, "
        "mass and inertia scaled by a seeded factor uniform within 1 ± this (0: Winter's "
        "body); the trial's participant stays the nominal one")
    contact_stiffness_npm: float | None = setting(None,
        "the walker's contact stiffness K_p (N/m; None: the model's own, 1e5)")
    contact_damping_spm: float | None = setting(None,
        "the walker's contact damping K_d (s/m; None: the model's own, 1.0)")
    noise_correlation_s: float = setting(0.0,
        "time constant (s) of the joint-angle noise, an AR(1) process of standard deviation "
        "noise_deg (0: white)")

    belt_centred: bool = setting(False,
        "centre the perturbation so the mean belt speed is the one asked for (off: the "
        "mean is up to 0.08 m/s off, as in the trials the recovery tests were measured on; "
        "the default changes when they are re-measured)")

    def __post_init__(self) -> None:
        # belt_std_mps and torque_rate_weight are checked, not converted, so they enter the
        # NLP exactly as given
        for name, low, high, unit in (("belt_speed_mps", 0.5, 2.0, "m/s"),
                                      ("duration_s", 1.0, 120.0, "s"),
                                      ("noise_deg", 0.0, 10.0, "deg")):
            object.__setattr__(self, name, check_number(name, getattr(self, name), low, high,
                                                        unit))
        check_number("belt_std_mps", self.belt_std_mps, 0.0, 0.5, "m/s")
        check_number("belt_cutoff_hz", self.belt_cutoff_hz, 0.1, 10.0, "Hz")
        check_number("torque_rate_weight", self.torque_rate_weight, 0.0, 1e6, "per (kN m/s)²")
        check_true_gains(self.gains)
        if self.seed < 0:
            raise InputError("seed", f"{self.seed} is negative", "a non-negative integer")
        if self.torque_knot_interval is not None and not 1 <= self.torque_knot_interval <= 50:
            raise InputError("torque_knot_interval", f"{self.torque_knot_interval} is out of "
                             "range", "1 to 50 nodes, or None")
        check_number("contact_margin_bw", self.contact_margin_bw, 0.0, 0.04, "body weights")
        if not 10 <= self.nodes_per_second <= 1000:
            raise InputError("nodes_per_second", f"{self.nodes_per_second} is out of range",
                             "10 to 1000 Hz")
        if not 1 <= self.max_phase_passes <= 10:
            raise InputError("max_phase_passes", f"{self.max_phase_passes} is out of range",
                             "1 to 10")
        for name, low, high, unit, optional in (
                ("body_spread", 0.0, BODY_SPREAD_MAX, "", False),
                ("contact_stiffness_npm", 1e4, 1e6, "N/m", True),
                ("contact_damping_spm", 0.0, 5.0, "s/m", True),
                ("noise_correlation_s", 0.0, 2.0, "s", False)):
            if not (optional and getattr(self, name) is None):
                object.__setattr__(self, name, check_number(name, getattr(self, name), low, high,
                                                            unit))

    @property
    def nodes(self) -> int:
        return int(round(self.duration_s * self.nodes_per_second)) + 1


_DEFAULTS = SyntheticSettings()


def belt_speed_profile(time_s: np.ndarray, mean_mps: float,
                       std_mps: float = _DEFAULTS.belt_std_mps,
                       cutoff_hz: float = _DEFAULTS.belt_cutoff_hz, seed: int = 0,
                       centred: bool = _DEFAULTS.belt_centred) -> np.ndarray:
    """Random belt speed (m/s): white noise low-passed at ``cutoff_hz``, scaled to ``std_mps``.

    The first and last half second ramp in and out, so the trial starts and ends at
    ``mean_mps``. With ``centred`` the perturbation is centred under the ramp, so the mean is
    ``mean_mps``; without, the mean is off by up to 0.08 m/s (the default, which the recovery
    tests' synthetic trials keep).
    """
    from scipy.signal import butter, sosfiltfilt  # imported here: it takes a second to load

    rng = np.random.default_rng(seed)
    rate = 1.0 / (time_s[1] - time_s[0])
    noise = rng.standard_normal(len(time_s) + 200)
    sos = butter(2, cutoff_hz, fs=rate, output="sos")
    smooth = sosfiltfilt(sos, noise)[100:-100]
    ramp = np.clip(np.minimum(time_s - time_s[0], time_s[-1] - time_s) / 0.5, 0.0, 1.0)
    if centred:
        smooth = smooth - np.sum(smooth * ramp) / np.sum(ramp)
    shaped = smooth * ramp
    if std_mps > 0:
        shaped *= std_mps / np.std(shaped)
    return mean_mps + shaped


def body_factors(spread: float, seed: int) -> dict[str, dict[str, float]]:
    """Seeded factors on each segment's length, mass and inertia, uniform within
    1 ± ``spread`` (both legs alike)."""
    spread = check_number("body_spread", spread, 0.0, BODY_SPREAD_MAX)
    rng = np.random.default_rng(seed + 2_000_003)  # a stream of its own: belt, noise unchanged
    return {segment: {quantity: float(1.0 + spread * rng.uniform(-1.0, 1.0))
                      for quantity in BODY_QUANTITIES} for segment in SEGMENTS}


def angle_noise_rad(rng: np.random.Generator, shape: tuple[int, int], noise_deg: float,
                    correlation_s: float = 0.0, sample_interval_s: float = 0.02) -> np.ndarray:
    """Joint-angle noise (rad), nodes × angles, of standard deviation ``noise_deg``: white, or
    with ``correlation_s > 0`` an AR(1) process of that time constant (autocorrelation
    exp(−lag / correlation_s)), each column scaled to the standard deviation exactly."""
    sigma = np.radians(noise_deg)
    if correlation_s <= 0:
        return rng.normal(0.0, sigma, shape)
    a = float(np.exp(-sample_interval_s / correlation_s))
    innovations = rng.standard_normal(shape)
    noise = np.empty(shape)
    noise[0] = innovations[0]  # the stationary distribution
    for k in range(1, shape[0]):
        noise[k] = a * noise[k - 1] + np.sqrt(1.0 - a * a) * innovations[k]
    return noise * (sigma / np.std(noise, axis=0))


def walker_model(model: GaitModel, participant: Participant,
                 factors: Mapping[str, Mapping[str, float]] | None = None,
                 stiffness_npm: float | None = None,
                 damping_spm: float | None = None) -> GaitModel:
    """The model of the synthetic walker: ``model`` itself, or the participant's body scaled by
    ``factors`` (:func:`pinid.anthropometry.scaled_body`) and/or ``model``'s contact with the
    stiffness (N/m) and damping (s/m) given."""
    if factors is None and stiffness_npm is None and damping_spm is None:
        return model
    contact = model.contact or ContactParameters()
    if stiffness_npm is not None:
        contact = replace(contact, stiffness_npm=stiffness_npm)
    if damping_spm is not None:
        contact = replace(contact, damping_spm=damping_spm)
    if factors is None:
        return GaitModel.from_xml(model.urdf_xml, contact, gravity=model.gravity)
    from .urdf import urdf_string

    return GaitModel.from_xml(urdf_string(participant, factors), contact, gravity=model.gravity)


def truth_walker(trial: Trial, model: GaitModel | None = None) -> GaitModel:
    """The model of the walker that made a synthetic ``trial`` (its ``truth``'s body factors
    and contact) around ``model`` (default: the trial participant's); ``model`` itself for a
    trial inside its class."""
    truth = trial.truth or {}
    if model is None:
        model = GaitModel.from_participant(trial.participant)
    contact, own = truth.get("contact") or {}, model.contact or ContactParameters()
    stiffness, damping = contact.get("stiffness_npm"), contact.get("damping_spm")
    return walker_model(model, trial.participant, (truth.get("body") or {}).get("factors"),
                        None if stiffness == own.stiffness_npm else stiffness,
                        None if damping == own.damping_spm else damping)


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
    settings: SyntheticSettings = field(default_factory=SyntheticSettings)


def _synthetic_objective(schedule, target: ca.DM, settings: SyntheticSettings):
    """blocks → the synthetic walker's objective: stay close to the periodic gait ``target``
    (deg, pelvis cm) with small, smooth open-loop torques."""
    angle_rows = [2, 3, 4, 5, 6, 7, 8]
    active = schedule.torque_active()
    nodes = schedule.nodes

    def objective(blocks):
        q, tau_open = blocks["q"], blocks["tau_open"]
        angles = ca.sumsqr((q[angle_rows, :] - target[angle_rows, :]) * (180 / np.pi))
        pelvis = ca.sumsqr((q[0:2, :] - target[0:2, :]) * 100.0)  # cm
        smooth = settings.torque_rate_weight * ca.sumsqr(
            masked_torque_rate(tau_open, active, settings.nodes_per_second))
        return (angles + pelvis + 1e-4 * ca.sumsqr(tau_open) + smooth) / nodes

    return objective


def closed_loop_backend(backend: str | Backend = "ipopt", **options) -> Backend:
    """The backend of the synthesis's closed-loop solve (a Backend object is used as given),
    asked for a scaled dynamics violation of 1e-10
    (rows are scaled by body weight: ≈ 1e-7 N, so the stored motion satisfies the dynamics
    to well below 1e-6 N m at every node). ``options`` go to the backend, IPOPT's after
    :data:`pinid.closed_loop.IPOPT_OPTIONS`.

    IPOPT takes the dynamics' derivatives node by node (``separable=True``, its default;
    :mod:`backends.separable`) and the rest on the expanded SX graph (``expand=None``): the
    same iterations cost about twice as much on the MX graph (``expand=False``;
    ``bench/synth.py`` measures it).
    """
    if not isinstance(backend, str):
        return check_closed_loop_backend(backend)
    if backend.strip().lower() == "ipopt":
        options = {**IPOPT_OPTIONS, **options}
    return check_closed_loop_backend(
        get_backend(backend, **{"constr_viol_tol": 1e-10, **options}))


def _solve_with_settled_phases(model, time_s, belt, schedule, path, target, guess, settings,
                               solver, say):
    """Solve the closed loop until the events detected from its contact forces give back the
    phases it was solved with: (unpacked solution, forces 8 × N, events, last result,
    iterations).

    The contact constraints (load above/below the detection threshold by a margin at
    contact/swing nodes) make the detected events reproduce the phases; the further passes are
    a safety net.
    """
    weight = model.mass_kg * GRAVITY_MPS2
    iterations = 0
    for _ in range(settings.max_phase_passes):
        problem = build_closed_loop_problem(model, time_s, belt, schedule, path,
                                            _synthetic_objective(schedule, target, settings),
                                            *guess, gains=settings.gains,
                                            contact_margin_bw=settings.contact_margin_bw,
                                            torque_knot_interval=settings.torque_knot_interval,
                                            torque_knots_at_phase_changes=(
                                                settings.torque_knots_at_phase_changes))
        result = solver.solve(problem.nlp)
        iterations += result.iterations
        if not result.converged:
            raise PinidError(f"synthetic trial did not converge ({result.status.value}: "
                             f"{result.message})")
        values = problem.unpack(result.x)
        q, v = values["q"], values["v"]
        grf = np.column_stack([np.array(model.contact_forces(q[:, k], v[:, k], belt[k])).ravel(
            order="F") for k in range(len(time_s))])
        events = gait_events(time_s, grf, weight)
        detected = phase_schedule(time_s, events)
        if detected.swings == schedule.swings:
            return values, grf, events, result, iterations
        say(f"      phases moved ({len(detected.swings)} swings); re-solving with them")
        schedule, guess = detected, (q, v, values["tau_open"])
    raise PinidError("synthetic trial: gait phases did not settle in "
                     f"{settings.max_phase_passes} passes")


def make_synthetic_trial(
    model: GaitModel,
    participant: Participant,
    belt_speed_mps: float = _DEFAULTS.belt_speed_mps,
    duration_s: float = _DEFAULTS.duration_s,
    gains: Gains = _DEFAULTS.gains,
    noise_deg: float = _DEFAULTS.noise_deg,
    belt_std_mps: float = _DEFAULTS.belt_std_mps,
    seed: int = _DEFAULTS.seed,
    backend="ipopt",
    progress: bool = False,
    periodic: PeriodicGait | None = None,
    torque_rate_weight: float = _DEFAULTS.torque_rate_weight,
    torque_knot_interval: int | None = _DEFAULTS.torque_knot_interval,
    torque_knots_at_phase_changes: bool = _DEFAULTS.torque_knots_at_phase_changes,
    body_spread: float = _DEFAULTS.body_spread,
    contact_stiffness_npm: float | None = _DEFAULTS.contact_stiffness_npm,
    contact_damping_spm: float | None = _DEFAULTS.contact_damping_spm,
    noise_correlation_s: float = _DEFAULTS.noise_correlation_s,
    belt_centred: bool = _DEFAULTS.belt_centred,
) -> SyntheticTrial:
    """A perturbed trial made by the closed loop with ``gains`` (see the module docstring);
    the arguments are :class:`SyntheticSettings`' fields.

    The open-loop torques are piecewise linear with knots every ``torque_knot_interval`` nodes
    (None: free at every node), smoothed further by ``torque_rate_weight``. ``model`` is the
    identification's model of ``participant``; the walker that makes the motion is
    :func:`walker_model` (``model`` itself unless ``body_spread`` or a contact parameter is
    set), whose periodic gait ``periodic`` must then be left to None.
    """
    settings = SyntheticSettings(belt_speed_mps, duration_s, gains, noise_deg, belt_std_mps,
                                 seed=seed, torque_rate_weight=torque_rate_weight,
                                 torque_knot_interval=torque_knot_interval,
                                 torque_knots_at_phase_changes=torque_knots_at_phase_changes,
                                 body_spread=body_spread,
                                 contact_stiffness_npm=contact_stiffness_npm,
                                 contact_damping_spm=contact_damping_spm,
                                 noise_correlation_s=noise_correlation_s,
                                 belt_centred=belt_centred)
    speed, duration, noise = settings.belt_speed_mps, settings.duration_s, settings.noise_deg
    factors = body_factors(settings.body_spread, seed) if settings.body_spread > 0 else None
    walker = walker_model(model, participant, factors, settings.contact_stiffness_npm,
                          settings.contact_damping_spm)
    if periodic is not None and walker is not model:
        raise InputError("periodic", "was given for a walker other than the model (body_spread "
                         "or a contact parameter set)", "None: the walker's own gait is solved")
    model = walker
    start = time.perf_counter()
    say = print if progress else (lambda *a, **k: None)
    if periodic is None:
        say(f"[1/3] periodic gait at {speed:.2f} m/s (predictive simulation)")
        periodic = periodic_gait(model, speed, progress=progress)
    nominal_trial = periodic_trial(model, periodic, participant, cycles=3)
    lengths = model.segment_lengths_m
    swing_fit = fit_swing_path(measured_swings(nominal_trial, lengths["thigh"], lengths["shank"]),
                               model.leg_length_m)

    nodes = settings.nodes
    time_s = np.linspace(0.0, duration, nodes)
    nominal = _resample_periodic(periodic, time_s)
    weight = model.mass_kg * GRAVITY_MPS2
    schedule = phase_schedule(time_s, gait_events(time_s, nominal["grf"], weight))
    belt = belt_speed_profile(time_s, speed, belt_std_mps, settings.belt_cutoff_hz, seed=seed,
                              centred=settings.belt_centred)

    say(f"[2/3] closed loop with true gains, {duration:.0f} s, {nodes} nodes")
    values, grf, events, result, iterations = _solve_with_settled_phases(
        model, time_s, belt, schedule, swing_fit.path, ca.DM(nominal["q"]),
        (nominal["q"], nominal["v"], nominal["tau"]), settings, closed_loop_backend(backend),
        say)
    q = values["q"]

    say("[3/3] measurement noise and gait events")
    rng = np.random.default_rng(seed + 1_000_003)
    measured = q.T.copy()
    measured[:, 2:] += angle_noise_rad(rng, measured[:, 2:].shape, noise,
                                       settings.noise_correlation_s, time_s[1] - time_s[0])
    truth = _truth(settings, model, factors, belt, swing_fit, values, grf, time_s, result,
                   iterations)
    trial = Trial(participant, time_s, belt, measured, events, truth=truth,
                  name=f"{participant.name}_synthetic_{speed:.1f}")
    return SyntheticTrial(trial, periodic, swing_fit, result.status.value, iterations,
                          time.perf_counter() - start, settings)


def _truth(settings: SyntheticSettings, model: GaitModel, factors, belt: np.ndarray,
           swing_fit: SwingPathFit, values: dict, grf: np.ndarray, time_s: np.ndarray, result,
           iterations: int) -> dict[str, Any]:
    """A synthetic trial's ``truth``: how it was made (settings, the walker's body and
    contact, the swing path, the solve) and its clean motion (q, v, τ, forces; rows are
    nodes)."""
    return {
        "kind": "synthetic perturbed trial (closed loop with known gains)",
        "gains": settings.gains.to_dict(),
        "noise_deg": settings.noise_deg,
        "noise_correlation_s": settings.noise_correlation_s,
        "seed": settings.seed,
        "belt_speed_mean_mps": settings.belt_speed_mps,
        "belt_speed_std_mps": float(np.std(belt)),
        "swing_path": swing_fit.path.to_dict(),
        "torque_rate_weight": settings.torque_rate_weight,
        "torque_knot_interval": settings.torque_knot_interval,
        "torque_knots_at_phase_changes": settings.torque_knots_at_phase_changes,
        "q": values["q"].T, "v": values["v"].T, "tau": values["tau_total"].T,
        "grf": {"time_s": time_s, "forces": grf.T},
        "contact": model.contact.to_dict() if model.contact else None,
        "body": {"spread": settings.body_spread, "factors": factors,
                 "mass_kg": model.mass_kg, "segment_lengths_m": model.segment_lengths_m},
        "solver": {"status": result.status.value, "iterations": iterations,
                   "wall_time_s": result.wall_time_s},
    }
