"""Data-driven initial guess of the six controller gains, before any NLP.

Both halves of the controller (:mod:`pinid.controller`) are linear in their gains once the
motion is known, so least squares on the trial's own (low-passed) motion estimates them.

**Foot placement, P1 and P2 (gait paper Eq. 3).** At every swing node the controller aims the
swing ankle at

    x_fp = (P1·x_p + P2·ẋ_p/ω0) · exp(ω0·Δt),   ω0 = sqrt(g/L),

relative to the stance ankle, where x_p, ẋ_p are the pelvis (hip centre) position and velocity
relative to the stance ankle (:func:`~pinid.controller.ankle_relative_to_pelvis` of the stance
leg, negated; the velocity is its time derivative along v) and Δt the swing time left. At the
heel-strike node (τ = 1, Δt = 0) the swing path ends at that target, so the measured placement
— swing ankle x minus stance ankle x at that node — is P1·x_p + P2·ẋ_p/ω0 with the pelvis state
of the same node: one row of a linear least-squares problem per step (``"heel_strike"``).

The reference is only tracked by the PD, and tracking lags most at touchdown. The
``"path"`` estimator uses every swing node instead: the swing path (Eq. 4) in x is

    x_ref(τ) = x_0 + A(τ)·(x_fp − x_p,then − x_0),  A(τ) = Σ A_n τⁿ,

with x_0 the swing ankle at toe-off and x_p,then = x_p cosh(ω0Δt) + ẋ_p/ω0 sinh(ω0Δt) the
pelvis at touchdown (linear inverted pendulum), so

    x_sw − x_0 + A·(x_0 + x_p,then) = P1·A·e·x_p + P2·A·e·ẋ_p/ω0,   e = exp(ω0·Δt),

again linear in P1, P2, with the measured swing ankle x_sw in place of x_ref.

**Swing PD gains (Eq. 6).** Where a leg swings, its hip and knee torques are PD only:

    τ_j = Kp_j·(r_j − q_j) + Kd_j·(ṙ_j − v_j),   j ∈ {hip, knee},

with the reference r from the foot-placement target through the swing path and the IK (Eq. 5)
— :meth:`~pinid.controller.SwingController.reference`, evaluated with the P1, P2 estimate —
and ṙ its backward difference between nodes, exactly as :mod:`pinid.closed_loop` forms it.
Given the joint torques along the data (inverse dynamics of the low-passed motion, or the
torques of an open-loop fit), (Kp_j, Kd_j) is a two-unknown least-squares problem per joint,
solved within the gain bounds (``scipy.optimize.lsq_linear``).

Velocities come from backward differences of the low-passed angles, as the collocation's
kinematic rows define them: raw 0.5° noise at 50 Hz would put about 0.5 m/s of noise on ẋ_p.

Why these choices (``bench/basins.py`` measures where the estimate starts the identification):

- on exact data (true motion, velocities and torques) ``"heel_strike"`` is the more accurate
  estimate of P1, P2 (only the PD tracking error at touchdown separates the foot from its
  target), and the PD least squares at the true P1, P2 returns the PD gains exactly.
- on noisy angles ``"heel_strike"`` fails: the velocities at the touchdown node carry the
  impact transient, so the low-passed ẋ_p there is off by more than its step-to-step spread,
  and x_p and ẋ_p are strongly correlated across steps. ``"path"`` averages over the swing
  and stays within tens of percent — the default; the NLP corrects that much.
- the swing PD fit on noisy angles explains little of the inverse-dynamics torques, because
  tracking errors of about a degree are not resolved by the data; the start then takes
  :data:`PD_FALLBACK`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import lsq_linear

from ..controller import SwingController, ankle_relative_to_pelvis
from ..conventions import COORDINATES, GRAVITY_MPS2
from ..errors import InputError
from ..gains import GAIN_BOUNDS, GAIN_NAMES, Gains
from ..model import GaitModel
from ..phases import PhaseSchedule, Swing, phase_schedule
from ..swing_path import SwingPath

DEFAULT_CUTOFF_HZ = 4.0
"""Low-pass (Hz) of the angles before differencing: below the stage-0 cutoff, since the
``"path"`` estimate of P1, P2 loses accuracy as more of the noise passes."""
DEFAULT_METHOD = "path"
FOOT_PLACEMENT_METHODS = ("heel_strike", "path")
MIN_STEPS = 3
PD_MIN_R2 = 0.5
"""Below this share of the swing torques' variance explained, the PD least squares is not
trusted and the start takes :data:`PD_FALLBACK` (see :func:`informed_gains`)."""
PD_FALLBACK = {"Kp_hip": math.sqrt(500.0 * 5000.0), "Kd_hip": math.sqrt(100.0 * 1000.0),
               "Kp_knee": math.sqrt(500.0 * 5000.0), "Kd_knee": math.sqrt(100.0 * 1000.0)}
"""Geometric centre of the paper's PD bounds (N m/rad, N m s/rad): no information."""


@dataclass(frozen=True)
class FootPlacementEstimate:
    """Least-squares P1, P2 (–), the RMS of the placement residual (m), steps and rows used."""

    P1: float
    P2: float
    residual_rms_m: float
    steps: int
    rows: int
    method: str


@dataclass(frozen=True)
class PDEstimate:
    """Least-squares swing PD gains (N m/rad, N m s/rad), each joint's torque residual RMS and
    torque RMS (N m) over the swing nodes used, and whether a gain ended on its bound."""

    gains: dict[str, float]
    residual_rms_nm: dict[str, float]
    torque_rms_nm: dict[str, float]
    on_bound: dict[str, bool]
    nodes: int


@dataclass(frozen=True)
class InformedStart:
    """The informed gains and the two estimates they come from."""

    gains: Gains
    foot_placement: FootPlacementEstimate
    pd: PDEstimate
    diagnostics: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Plain-data summary (for printing or storing with a result)."""
        return {"gains": self.gains.to_dict(),
                "foot_placement": {"method": self.foot_placement.method,
                                   "residual_rms_m": self.foot_placement.residual_rms_m,
                                   "steps": self.foot_placement.steps},
                "pd": {"residual_rms_nm": self.pd.residual_rms_nm,
                       "torque_rms_nm": self.pd.torque_rms_nm,
                       "on_bound": self.pd.on_bound, "nodes": self.pd.nodes},
                **self.diagnostics}


def backward_velocities(q: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    """v (9 × N, SI) by backward differences of q (9 × N), as the collocation defines them;
    v at node 0 copies node 1."""
    h = np.diff(np.asarray(time_s, float))
    v = np.empty_like(q)
    v[:, 1:] = np.diff(q, axis=1) / h
    v[:, 0] = v[:, 1]
    return v


def smooth_motion(trial, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> tuple[np.ndarray, np.ndarray]:
    """(q, v), each 9 × N: the trial's coordinates low-passed at ``cutoff_hz`` (zero-lag
    Butterworth) and their backward differences."""
    from scipy.signal import butter, sosfiltfilt

    if not 0 < cutoff_hz <= 25:
        raise InputError("cutoff_hz", f"{cutoff_hz} is out of range", "0 to 25 Hz")
    rate = trial.sample_rate_hz
    sos = butter(4, min(cutoff_hz, 0.4 * rate), fs=rate, output="sos")
    q = sosfiltfilt(sos, np.asarray(trial.q, float), axis=0).T
    return q, backward_velocities(q, trial.time_s)


def _ankle_function(model: GaitModel) -> ca.Function:
    """(q, v) → [x_r, x_l, ẋ_r, ẋ_l]: each ankle's x relative to the pelvis (m) and its rate."""
    lengths = model.segment_lengths_m
    q, v = ca.SX.sym("q", len(COORDINATES)), ca.SX.sym("v", len(COORDINATES))
    x = [ankle_relative_to_pelvis(q, side, lengths["thigh"], lengths["shank"])[0]
         for side in ("r", "l")]
    rates = [ca.jtimes(xi, q, v) for xi in x]
    return ca.Function("ankle_x", [q, v], [ca.vertcat(*x, *rates)])


def _swing_nodes(schedule: PhaseSchedule) -> list[tuple[Swing, np.ndarray]]:
    return [(swing, np.arange(swing.start + 1, swing.end + 1)) for swing in schedule.swings]


def foot_placement_rows(model: GaitModel, schedule: PhaseSchedule, q: np.ndarray,
                        v: np.ndarray, method: str = DEFAULT_METHOD,
                        swing_path: SwingPath | None = None,
                        tau_window: tuple[float, float] = (0.0, 1.0)):
    """Design matrix (rows × 2) and target (rows) of the P1, P2 least squares; see the module.

    ``method`` ``"heel_strike"``: one row per swing, at its heel-strike node; ``"path"``: one
    row per swing node (needs ``swing_path``). Rows also carry the swing index (rows).
    """
    if method not in FOOT_PLACEMENT_METHODS:
        raise InputError("method", f"{method!r} is unknown", " or ".join(FOOT_PLACEMENT_METHODS))
    if method == "path" and swing_path is None:
        raise InputError("swing_path", "is missing", "the swing path for method 'path'")
    ankles = np.array(_ankle_function(model).map(q.shape[1])(q, v))
    leg = model.leg_length_m
    omega0 = math.sqrt(GRAVITY_MPS2 / leg)
    design, target, owner = [], [], []
    for index, (swing, nodes) in enumerate(_swing_nodes(schedule)):
        sw, st = (0, 1) if swing.side == "r" else (1, 0)
        if method == "heel_strike":
            nodes = nodes[-1:]
        pelvis_x, pelvis_xdot = -ankles[st, nodes], -ankles[2 + st, nodes]
        swing_x = ankles[sw, nodes]
        if method == "heel_strike":
            design.append(np.column_stack([pelvis_x, pelvis_xdot / omega0]))
            target.append(swing_x + pelvis_x)  # swing ankle relative to the stance ankle
        else:
            tau = (nodes - swing.start) / (swing.end - swing.start)
            inside = (tau >= tau_window[0]) & (tau <= tau_window[1])
            nodes, tau = nodes[inside], tau[inside]
            pelvis_x, pelvis_xdot = -ankles[st, nodes], -ankles[2 + st, nodes]
            swing_x = ankles[sw, nodes]
            phase = omega0 * (swing.end - nodes) * schedule.h_s
            shape = np.asarray(swing_path.shape(tau)[0], float)
            grow = shape * np.exp(phase)
            x0 = ankles[sw, swing.start]
            then = pelvis_x * np.cosh(phase) + pelvis_xdot / omega0 * np.sinh(phase)
            design.append(np.column_stack([grow * pelvis_x, grow * pelvis_xdot / omega0]))
            target.append(swing_x - x0 + shape * (x0 + then))
        owner.append(np.full(len(nodes), index))
    if not design:
        return np.zeros((0, 2)), np.zeros(0), np.zeros(0, int)
    return np.vstack(design), np.concatenate(target), np.concatenate(owner)


def estimate_foot_placement(model: GaitModel, schedule: PhaseSchedule, q: np.ndarray,
                            v: np.ndarray, method: str = DEFAULT_METHOD,
                            swing_path: SwingPath | None = None,
                            tau_window: tuple[float, float] = (0.0, 1.0)
                            ) -> FootPlacementEstimate:
    """P1, P2 by least squares of the measured foot placements (module docstring, Eq. 3);
    ``tau_window`` limits the ``"path"`` rows to swing nodes with τ inside it."""
    design, target, owner = foot_placement_rows(model, schedule, q, v, method, swing_path,
                                                tau_window)
    steps = len(np.unique(owner))
    if steps < MIN_STEPS:
        raise InputError("trial.events", f"give {steps} complete swings",
                         f"at least {MIN_STEPS} toe-off → heel-strike swings")
    solution, *_ = np.linalg.lstsq(design, target, rcond=None)
    residual = design @ solution - target
    return FootPlacementEstimate(float(solution[0]), float(solution[1]),
                                 float(np.sqrt(np.mean(residual**2))), steps, len(target),
                                 method)


def swing_references(model: GaitModel, schedule: PhaseSchedule, swing_path: SwingPath,
                     q: np.ndarray, v: np.ndarray, P1: float, P2: float):
    """The controller's swing references along the data: ``(reference, rate)``, each
    4 × N (r hip, r knee, l hip, l knee; rad, rad/s), zero outside swings. The rate is the
    backward difference between nodes, as :mod:`pinid.closed_loop` forms it."""
    lengths = model.segment_lengths_m
    controller = SwingController(lengths["thigh"], lengths["shank"], model.leg_length_m,
                                 swing_path)
    functions = {}
    for side in ("r", "l"):
        qs, vs, q0 = (ca.SX.sym(n, len(COORDINATES)) for n in ("q", "v", "q_start"))
        tau, left = ca.SX.sym("tau"), ca.SX.sym("left")
        hip, knee = controller.reference(qs, vs, q0, side, tau, left, P1, P2)
        functions[side] = ca.Function("reference", [qs, vs, q0, tau, left],
                                      [ca.vertcat(hip, knee)])
    reference = np.zeros((4, q.shape[1]))
    rate = np.zeros_like(reference)
    for swing in schedule.swings:
        nodes = np.arange(swing.start, swing.end + 1)  # toe-off node: τ = 0, for the rate
        tau = (nodes - swing.start) / (swing.end - swing.start)
        left = (swing.end - nodes) * schedule.h_s
        q0 = np.repeat(q[:, [swing.start]], len(nodes), axis=1)
        values = np.array(functions[swing.side].map(len(nodes))(q[:, nodes], v[:, nodes], q0,
                                                                 tau[None, :], left[None, :]))
        rows = slice(0, 2) if swing.side == "r" else slice(2, 4)
        reference[rows, nodes[1:]] = values[:, 1:]
        rate[rows, nodes[1:]] = np.diff(values, axis=1) / schedule.h_s
    return reference, rate


def estimate_pd_gains(model: GaitModel, schedule: PhaseSchedule, swing_path: SwingPath,
                      q: np.ndarray, v: np.ndarray, tau: np.ndarray, P1: float, P2: float,
                      gain_bounds: dict | None = None) -> PDEstimate:
    """Swing hip and knee (Kp, Kd) by bounded least squares of the torques ``tau`` (6 × N,
    N m, leg-joint order) on the tracking errors of the controller's references (Eq. 6)."""
    bounds = {**GAIN_BOUNDS, **(gain_bounds or {})}
    reference, rate = swing_references(model, schedule, swing_path, q, v, P1, P2)
    gains, residual_rms, torque_rms, on_bound = {}, {}, {}, {}
    used = 0
    for joint, offset in (("hip", 0), ("knee", 1)):
        design, target = [], []
        for side, row in (("r", 0), ("l", 2)):
            swinging = schedule.swinging[side]
            coordinate = COORDINATES.index(f"{side}_{joint}")
            error = reference[row + offset, swinging] - q[coordinate, swinging]
            error_rate = rate[row + offset, swinging] - v[coordinate, swinging]
            design.append(np.column_stack([error, error_rate]))
            target.append(tau[coordinate - 3, swinging])
        design, target = np.vstack(design), np.concatenate(target)
        used = len(target)
        names = (f"Kp_{joint}", f"Kd_{joint}")
        low = np.array([bounds[n][0] for n in names])
        high = np.array([bounds[n][1] for n in names])
        # Columns scaled to unit norm: Kp and Kd differ by an order of magnitude.
        scale = np.maximum(np.linalg.norm(design, axis=0), 1e-12)
        fit = lsq_linear(design / scale, target, bounds=(low * scale, high * scale),
                         method="bvls")
        values = fit.x / scale
        residual = design @ values - target
        for n, value, lo, hi in zip(names, values, low, high, strict=True):
            gains[n] = float(value)
            on_bound[n] = bool(np.isclose(value, lo, rtol=1e-6) or np.isclose(value, hi,
                                                                              rtol=1e-6))
        residual_rms[joint] = float(np.sqrt(np.mean(residual**2)))
        torque_rms[joint] = float(np.sqrt(np.mean(target**2)))
    return PDEstimate(gains, residual_rms, torque_rms, on_bound, used)


def inverse_dynamics_torques(model: GaitModel, trial, q: np.ndarray,
                             v: np.ndarray) -> np.ndarray:
    """Joint torques (6 × N, N m) that make the model (with its contact) move along (q, v):
    inverse dynamics with backward-difference accelerations, as the collocation's start."""
    nodes = q.shape[1]
    a = backward_velocities(v, trial.time_s)
    residual = model.residual.map(nodes)(q, v, a, np.zeros((6, nodes)),
                                         np.asarray(trial.belt_speed_mps, float)[None, :])
    return np.array(residual)[3:]


def informed_gains(trial, model: GaitModel, swing_path: SwingPath,
                   tau: np.ndarray | None = None, motion: tuple | None = None,
                   cutoff_hz: float = DEFAULT_CUTOFF_HZ, method: str = DEFAULT_METHOD,
                   gain_bounds: dict | None = None) -> InformedStart:
    """The informed start of ``trial``: P1, P2 from the foot placements, then the swing PD
    gains from the torques (module docstring), all within the gain bounds.

    Where the PD fit explains less than :data:`PD_MIN_R2` of a joint's swing torques (on
    0.5°-noise data it explains almost none: tracking errors of about a degree are not
    resolved by low-passed angles, and their inverse-dynamics torques are off by about the
    torques' own RMS), that joint's gains are :data:`PD_FALLBACK` (clipped into the bounds)
    and ``diagnostics["pd_fallback"]`` names the joint.

    ``motion`` = (q, v), 9 × N each (default: :func:`smooth_motion` at ``cutoff_hz``);
    ``tau`` (6 × N, N m; default: inverse dynamics of that motion), e.g. the torques of an
    open-loop fit.
    """
    q, v = smooth_motion(trial, cutoff_hz) if motion is None else motion
    if q.shape != (len(COORDINATES), len(trial.time_s)) or q.shape != v.shape:
        raise InputError("motion", f"has shapes {q.shape}, {v.shape}",
                         f"(q, v) of shape (9, {len(trial.time_s)}) each")
    schedule = phase_schedule(trial.time_s, trial.events)
    placement = estimate_foot_placement(model, schedule, q, v, method, swing_path)
    bounds = {**GAIN_BOUNDS, **(gain_bounds or {})}
    p1 = float(np.clip(placement.P1, *bounds["P1"]))
    p2 = float(np.clip(placement.P2, *bounds["P2"]))
    source = "given" if tau is not None else "inverse dynamics"
    if tau is None:
        tau = inverse_dynamics_torques(model, trial, q, v)
    pd = estimate_pd_gains(model, schedule, swing_path, q, v, tau, p1, p2, bounds)
    pd_gains, fallback = dict(pd.gains), []
    for joint in ("hip", "knee"):
        explained = 1.0 - (pd.residual_rms_nm[joint] / max(pd.torque_rms_nm[joint], 1e-12))**2
        if explained < PD_MIN_R2:
            fallback.append(joint)
            for name in (f"Kp_{joint}", f"Kd_{joint}"):
                pd_gains[name] = float(np.clip(PD_FALLBACK[name], *bounds[name]))
    gains = Gains(P1=p1, P2=p2, **pd_gains)
    return InformedStart(gains, placement, pd, {"cutoff_hz": cutoff_hz, "torques": source,
                                                 "pd_fallback": fallback})


def gain_errors_percent(gains: Gains, truth: dict) -> dict[str, float]:
    """(estimate − truth)/truth in percent for each gain."""
    return {n: 100.0 * (getattr(gains, n) - truth[n]) / abs(truth[n]) for n in GAIN_NAMES}
