"""Indirect identification of the foot-placement controller (gait paper 2.4, S3–S4).

Find the gains P = [P1, P2, Kp_hip, Kd_hip, Kp_knee, Kd_knee] and the open-loop torques that make
the closed-loop model reproduce a trial's six leg joint angles: backward-Euler collocation
(:mod:`pinid.closed_loop`) with objective 0.99 · mean squared angle error (deg²) + 0.01 · 1e-4 ·
mean squared open-loop torque (N² m²), solved from K random starts on any NLP backend.

Three choices go beyond the paper (:class:`IdentificationSettings`; each can be switched back),
all measured on synthetic 10-s trials with 0.5° noise:

- open-loop torques piecewise linear with knots every 5 nodes (0.1 s) instead of free at every
  node. With one torque per node the fit follows the noise (tracking RMS 0.30° < 0.50° noise,
  started at the exact truth) and the PD gains come out 16–38 % off: estimator bias. With knots
  the same solve ends at RMS 0.465° with every gain within 10 %.
- the model's contact phases follow the trial's gait events (vertical load above the detection
  threshold at stance nodes, below it in swing). Without them, starts from the data land in
  minima where the swing foot touches down early or late (knee 6–9° off at touchdown).
- each start solves two stages first: an open-loop fit (smooth per-node torques) to the data
  low-passed at 6 Hz, then the closed loop with the gains fixed at the start's values. Only
  then are the gains freed.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from backends import Backend, get_backend

from .anthropometry import Participant
from .closed_loop import TORQUE_KNOT_INTERVAL, build_closed_loop_problem, masked_torque_rate
from .controller import GAIN_BOUNDS, GAIN_NAMES, Gains
from .conventions import LEG_JOINTS
from .errors import InputError
from .io.atomic import write_text_atomic
from .model import GaitModel
from .phases import phase_schedule
from .swing_path import SwingPath, fit_swing_path, measured_swings
from .trial import Trial

RESULT_FORMAT = "pinid-identification-result"
TRACKING_WEIGHT = 0.99
TORQUE_WEIGHT = 0.01 * 1e-4
TORQUE_RATE_WEIGHT = 0.0
"""Default weight of the mean squared open-loop torque rate ((kN m/s)², see
:func:`~pinid.closed_loop.masked_torque_rate`): 0, because the knotted torques already cannot
follow the noise; 0.1 suited the paper's per-node torques (session-2 measurement)."""
STAGE0_CUTOFF_HZ = 6.0
CONTACT_MARGIN_BW = 0.0
FIXED_GAIN_STAGE = True
STAGE0_TORQUE_RATE_WEIGHT = 1.0
SIMILAR_BEST_TOLERANCE = 0.05
LEG_ROWS = list(range(3, 9))


@dataclass
class StartResult:
    """One start of the multi-start identification."""

    seed: int
    status: str
    objective: float
    gains: dict[str, float]
    initial_gains: dict[str, float]
    rms_deg: float
    r2: float
    iterations: int
    wall_time_s: float
    message: str
    r2_per_joint: dict[str, float] = field(default_factory=dict)
    q: np.ndarray | None = None
    grf: np.ndarray | None = None
    gain_standard_errors: dict[str, float | None] = field(default_factory=dict)
    """Linearised standard error of each gain (its units) for white angle noise of the fit's
    RMS (:func:`gain_standard_errors`); None for a gain on its bound."""

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def summary(self) -> dict[str, Any]:
        data = asdict(self)
        data.pop("q")
        data.pop("grf")
        return data


def fit_metrics(identified: np.ndarray, measured: np.ndarray) -> tuple[float, float, dict]:
    """(R² of the six leg angles stacked, RMS error in degrees, R² per joint); angles n × 6."""
    error = identified - measured
    centred = measured - measured.mean(axis=0)
    r2 = 1.0 - float(np.sum(error**2) / np.sum(centred**2))
    per_joint = {name: 1.0 - float(np.sum(error[:, j] ** 2) / np.sum(centred[:, j] ** 2))
                 for j, name in enumerate(LEG_JOINTS)}
    return r2, float(np.degrees(np.sqrt(np.mean(error**2)))), per_joint


def trial_swing_path(trial: Trial, model: GaitModel) -> SwingPath:
    """Swing path fitted (S2) to the trial's own measured swings."""
    lengths = model.segment_lengths_m
    return fit_swing_path(measured_swings(trial, lengths["thigh"], lengths["shank"]),
                          model.leg_length_m).path


def lowpass(q: np.ndarray, sample_rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """Zero-lag 4th-order Butterworth low-pass of each column of ``q`` (n × m)."""
    from scipy.signal import butter, sosfiltfilt

    cutoff = min(cutoff_hz, 0.4 * sample_rate_hz)
    return sosfiltfilt(butter(4, cutoff, fs=sample_rate_hz, output="sos"), q, axis=0)


def initial_guess(trial: Trial, model: GaitModel, rng: np.random.Generator,
                  perturbation_deg: float):
    """(q, v, τ) start of the solver: the trial's angles plus a smooth random perturbation
    (std ``perturbation_deg``), velocities by backward differences, and the joint torques of
    inverse dynamics (with contact) of that motion."""
    rate = trial.sample_rate_hz
    q = trial.q.copy()
    if perturbation_deg > 0:
        wobble = lowpass(rng.standard_normal(q[:, 2:].shape), rate, 1.0)
        wobble *= np.radians(perturbation_deg) / max(np.std(wobble), 1e-12)
        q[:, 2:] += wobble
    nodes = len(trial.time_s)
    # Backward differences, as the collocation's kinematic rows q_k − q_{k−1} = h v_k require:
    # central differences leave those rows violated and send the first Newton steps astray.
    v = np.vstack([np.zeros((1, 9)), np.diff(q, axis=0)]) / np.gradient(trial.time_s)[:, None]
    v[0] = v[1]
    a = np.vstack([np.zeros((1, 9)), np.diff(v, axis=0)]) / np.gradient(trial.time_s)[:, None]
    residual = model.residual.map(nodes)(q.T, v.T, a.T, np.zeros((6, nodes)),
                                         trial.belt_speed_mps[None, :])
    return q.T, v.T, np.clip(np.array(residual)[3:], -1000.0, 1000.0)


def _check_trial(trial: Trial) -> None:
    steps = np.diff(trial.time_s)
    if not np.allclose(steps, steps[0], rtol=1e-6, atol=1e-9):
        raise InputError("time_s", "is not uniformly sampled", "a uniform grid (resample first)")


def tracking_objective(trial: Trial, tracked, active: np.ndarray | None = None,
                       torque_weight: float = TORQUE_WEIGHT,
                       torque_rate_weight: float = TORQUE_RATE_WEIGHT):
    """0.99 · mean squared tracking error (deg; pelvis in cm) + torque regularisers.

    ``active`` (6 × N, default all) marks the open-loop torques (see
    :func:`~pinid.closed_loop.masked_torque_rate`). The returned objective carries
    ``residuals(blocks)``, r with objective == sumsqr(r), for Gauss–Newton Hessians.
    """
    rows = list(tracked)
    measured = ca.DM(trial.q.T[rows])
    nodes = len(trial.time_s)
    units = ca.repmat(ca.DM([100.0 if r < 2 else 180.0 / np.pi for r in rows]), 1, nodes)
    if active is None:
        active = np.ones((6, nodes), bool)

    def terms(blocks):
        error = (blocks["q"][rows, :] - measured) * units
        tau = blocks["tau_open"]
        rate = masked_torque_rate(tau, active, trial.sample_rate_hz)
        return ((TRACKING_WEIGHT / (len(rows) * nodes), error),
                (torque_weight / (6 * nodes), tau),
                (torque_rate_weight / (6 * nodes), rate))

    def objective(blocks):
        return sum(weight * ca.sumsqr(term) for weight, term in terms(blocks) if weight)

    def residuals(blocks):
        return ca.vertcat(*[np.sqrt(weight) * ca.vec(term)
                            for weight, term in terms(blocks) if weight])

    objective.residuals = residuals
    return objective


def gain_standard_errors(problem, x_raw, tracked_count: int, noise_deg: float
                         ) -> dict[str, float | None]:
    """Standard error of each identified gain (its own units) at the solution ``x_raw``.

    Linearised least squares (:mod:`pinid.uncertainty`): white noise of ``noise_deg`` on every
    tracked angle at every node, the states, torques and gains all free under the dynamics.
    It says how far the noise alone can move each gain; a gain on its bound gets None.
    """
    from .uncertainty import least_squares_covariance

    nlp = problem.nlp
    index, scale = problem.variables.locate("gains")
    nodes = problem.variables.nodes
    # tracking_objective's residuals: the tracked angles (deg, weighted) first, then priors.
    noise = np.zeros(nlp.residuals.numel())
    noise[:tracked_count * nodes] = np.sqrt(TRACKING_WEIGHT / (tracked_count * nodes)) * noise_deg
    covariance = least_squares_covariance(nlp, x_raw, index, noise)
    errors = np.sqrt(np.clip(np.diag(covariance), 0.0, None)) * np.abs(scale)
    return {n: (float(e) if covariance[i, i] > 0 else None)
            for i, (n, e) in enumerate(zip(GAIN_NAMES, errors, strict=True))}


def _draw_gains(rng: np.random.Generator, bounds: dict) -> Gains:
    """Start gains uniform within ``bounds`` (the first draws of a start's generator)."""
    return Gains(**{n: float(rng.uniform(*bounds[n])) for n in GAIN_NAMES})


@dataclass(frozen=True)
class IdentificationSettings:
    """How each start is posed and started (defaults are the measured best; see the module).

    - ``torque_knot_interval`` (nodes): open-loop torques piecewise linear between knots this
      many nodes apart (5 → 0.1 s at 50 Hz); ``1`` is the paper's one torque per node.
    - ``contact_margin_bw`` (body weights): each leg's vertical model load stays at least this
      far above the event-detection threshold (``contact_threshold_bw``) at the data's stance
      nodes and below it in swing, so the identified motion touches down when the data does;
      ``None`` drops these constraints (the paper's problem).
    - ``torque_rate_weight``: weight of the open-loop torque-rate prior ((kN m/s)²).
    - ``fixed_gain_stage``: before freeing the gains, solve the closed loop with the gains
      fixed at the start's values (a feasible closed-loop motion to start from).
    - ``stage0_cutoff_hz`` (Hz): low-pass of the data the open-loop stage 0 tracks.
    """

    torque_knot_interval: int | None = TORQUE_KNOT_INTERVAL
    contact_margin_bw: float | None = CONTACT_MARGIN_BW
    contact_threshold_bw: float = 0.05
    torque_rate_weight: float = TORQUE_RATE_WEIGHT
    torque_weight: float = TORQUE_WEIGHT
    fixed_gain_stage: bool = FIXED_GAIN_STAGE
    homotopy: bool = True
    stage0_cutoff_hz: float = STAGE0_CUTOFF_HZ
    state_perturbation_deg: float = 0.5
    tracked: tuple[int, ...] = tuple(LEG_ROWS)

    def __post_init__(self) -> None:
        if self.torque_knot_interval is not None and not 1 <= self.torque_knot_interval <= 50:
            raise InputError("torque_knot_interval", f"{self.torque_knot_interval} is out of "
                             "range", "1 to 50 nodes, or None")
        if self.contact_margin_bw is not None and not 0 <= self.contact_margin_bw <= 0.04:
            raise InputError("contact_margin_bw", f"{self.contact_margin_bw} is out of range",
                             "0 to 0.04 body weights, or None")
        for name in ("torque_rate_weight", "torque_weight"):
            if not 0 <= getattr(self, name) <= 1e6:
                raise InputError(name, f"{getattr(self, name)} is out of range", "0 to 1e6")
        if not 0 < self.stage0_cutoff_hz <= 25:
            raise InputError("stage0_cutoff_hz", f"{self.stage0_cutoff_hz} is out of range",
                             "0 to 25 Hz")


def _stage_result(backend, problem, iterations: int):
    """Solve ``problem``; (its unpacked solution or None, iterations so far)."""
    result = get_backend(backend).solve(problem.nlp)
    usable = result.status.value in ("converged", "iteration_limit")
    return (problem.unpack(result.x) if usable else None), iterations + result.iterations


def _closed_loop_problem(trial: Trial, model: GaitModel, swing_path: SwingPath,
                         settings: IdentificationSettings, q, v, tau, gains: Gains | None,
                         gain_guess: Gains, bounds: dict):
    """The identification's closed-loop NLP (free gains when ``gains`` is None)."""
    schedule = phase_schedule(trial.time_s, trial.events)
    objective = tracking_objective(trial, settings.tracked, schedule.torque_active(),
                                   settings.torque_weight, settings.torque_rate_weight)
    return build_closed_loop_problem(
        model, trial.time_s, trial.belt_speed_mps, schedule, swing_path, objective,
        q, v, tau, gains=gains, gain_guess=gain_guess, gain_bounds=bounds,
        torque_knot_interval=settings.torque_knot_interval,
        contact_margin_bw=settings.contact_margin_bw,
        contact_threshold_bw=settings.contact_threshold_bw)


def expected_standard_errors(trial: Trial, model: GaitModel, noise_deg: float | None = None,
                             settings: IdentificationSettings | None = None
                             ) -> dict[str, float | None]:
    """Standard error of each gain (its units) that the identification can reach on a
    synthetic ``trial``, from its true motion and gains: how far angle noise of ``noise_deg``
    (default: the trial's own) moves the least-squares estimate, to first order. A design
    tool — e.g. whether a trial's duration and noise can pin the gains to 10 %.
    """
    truth = trial.truth or {}
    missing = [k for k in ("gains", "q", "v", "tau", "swing_path") if k not in truth]
    if missing:
        raise InputError("trial.truth", f"lacks {', '.join(missing)}",
                         "a synthetic trial (pinid synth) that stores its true motion")
    noise = truth.get("noise_deg") if noise_deg is None else noise_deg
    if noise is None or not 0 < float(noise) <= 10:
        raise InputError("noise_deg", f"{noise} is out of range", "0 to 10 deg")
    settings = settings or IdentificationSettings()
    gains = Gains.from_dict(truth["gains"])
    q, v, tau = (np.asarray(truth[k], float).T for k in ("q", "v", "tau"))
    # At the truth the open-loop torques are the true total torques outside the PD rows; the
    # builder's guess drops the PD rows and fits the knots, so x0 is the true solution.
    problem = _closed_loop_problem(trial, model, SwingPath.from_dict(truth["swing_path"]),
                                   settings, q, v, tau, None, gains, dict(GAIN_BOUNDS))
    return gain_standard_errors(problem, problem.nlp.x0, len(settings.tracked), float(noise))


def identification_problem(trial: Trial, model: GaitModel, swing_path: SwingPath,
                           seed: int = 1, initial_gains: Gains | None = None,
                           stage0_backend: str | Backend = "ipopt",
                           gain_bounds: dict | None = None,
                           settings: IdentificationSettings | None = None):
    """The closed-loop identification problem (free gains) of one seeded start, as
    :func:`solve_start` solves it: ``(problem, initial_gains, iterations of the stages)``.

    ``problem.nlp.x0`` is where the identification solve begins. With ``settings.homotopy``:
    stage 0, every joint open-loop with smooth per-node torques tracking all nine coordinates
    of the data low-passed at ``stage0_cutoff_hz``; then (``fixed_gain_stage``) the closed loop
    with the gains fixed at ``initial_gains``; both solved with ``stage0_backend``. Without
    it, the perturbed low-passed data. Gains start at ``initial_gains`` (uniform within the
    bounds from ``seed`` if None). Reproducible for a trial and seed, so backends can be
    compared on the same NLP from the same x0.
    """
    _check_trial(trial)
    settings = settings or IdentificationSettings()
    rng = np.random.default_rng(seed)
    bounds = {**GAIN_BOUNDS, **(gain_bounds or {})}
    if initial_gains is None:
        initial_gains = _draw_gains(rng, bounds)
    # The start follows the low-passed data: the swing reference depends on the stance leg's
    # velocity, so a start that follows the noise gives garbage references.
    smooth = dataclasses.replace(trial, q=lowpass(trial.q, trial.sample_rate_hz,
                                                  settings.stage0_cutoff_hz))
    q_guess, v_guess, tau_guess = initial_guess(smooth, model, rng,
                                                settings.state_perturbation_deg)
    schedule = phase_schedule(trial.time_s, trial.events)

    def closed_loop(gains, q, v, tau):
        return _closed_loop_problem(trial, model, swing_path, settings, q, v, tau, gains,
                                    initial_gains, bounds)

    iterations = 0
    if settings.homotopy:
        # Stage 0: every joint open-loop with smooth torques, tracking all nine low-passed
        # coordinates — a smooth, dynamically consistent motion close to the data (from raw
        # data the first Newton steps wander into poor local minima). No contact constraints
        # here: measured, they make this stage's touchdowns worse, not better.
        open_loop = dataclasses.replace(
            schedule, swings=(),
            swinging={side: np.zeros_like(f) for side, f in schedule.swinging.items()})
        staged, iterations = _stage_result(stage0_backend, build_closed_loop_problem(
            model, trial.time_s, trial.belt_speed_mps, open_loop, swing_path,
            tracking_objective(smooth, tuple(range(9)), open_loop.torque_active(),
                               settings.torque_weight, STAGE0_TORQUE_RATE_WEIGHT),
            q_guess, v_guess, tau_guess, gains=initial_gains), iterations)
        if staged is not None:
            q_guess, v_guess, tau_guess = staged["q"], staged["v"], staged["tau_total"]
        if settings.fixed_gain_stage:
            staged, iterations = _stage_result(
                stage0_backend, closed_loop(initial_gains, q_guess, v_guess, tau_guess),
                iterations)
            if staged is not None:
                q_guess, v_guess, tau_guess = staged["q"], staged["v"], staged["tau_total"]
    return closed_loop(None, q_guess, v_guess, tau_guess), initial_gains, iterations


def solve_start(trial: Trial, model: GaitModel, backend: Backend, swing_path: SwingPath,
                seed: int, gain_bounds: dict | None = None,
                initial_gains: Gains | None = None,
                settings: IdentificationSettings | None = None) -> StartResult:
    """One identification solve from a seeded random start; never raises on solver failure."""
    _check_trial(trial)
    given = initial_gains
    if initial_gains is None:  # the draw identification_problem makes from the same seed
        initial_gains = _draw_gains(np.random.default_rng(seed),
                                    {**GAIN_BOUNDS, **(gain_bounds or {})})
    start = time.perf_counter()
    try:
        problem, initial_gains, iterations = identification_problem(
            trial, model, swing_path, seed, given, backend, gain_bounds, settings)
        result = backend.solve(problem.nlp)
    except Exception as error:  # noqa: BLE001 - a failed start is recorded, never fatal
        return StartResult(seed, "failed", float("nan"), {}, initial_gains.to_dict(),
                           float("nan"), float("nan"), 0, time.perf_counter() - start,
                           f"{type(error).__name__}: {error}")
    values = problem.unpack(result.x)
    q = values["q"]
    r2, rms, per_joint = fit_metrics(q[LEG_ROWS].T, trial.q[:, LEG_ROWS])
    grf = np.column_stack([np.array(model.contact_forces(q[:, k], values["v"][:, k],
                                                         trial.belt_speed_mps[k])).ravel(
        order="F") for k in range(len(trial.time_s))])
    gains = Gains.from_array(values["gains"]).to_dict()
    standard_errors: dict[str, float | None] = {}
    if result.converged:
        try:
            standard_errors = gain_standard_errors(
                problem, result.x, len((settings or IdentificationSettings()).tracked), rms)
        except Exception:  # noqa: BLE001 - e.g. a singular KKT matrix: only the error bars
            standard_errors = {n: None for n in GAIN_NAMES}  # are lost, never the start
    return StartResult(seed, result.status.value, float(result.objective), gains,
                       initial_gains.to_dict(), rms, r2, iterations + result.iterations,
                       time.perf_counter() - start,
                       result.message, per_joint, q.T, grf.T,
                       gain_standard_errors=standard_errors)


@dataclass
class IdentificationResult:
    """Multi-start identification result (see :meth:`to_dict` for the file layout)."""

    backend: str
    trial_name: str
    starts: list[StartResult]
    truth: dict[str, Any]
    swing_path: SwingPath
    time_s: np.ndarray
    trial_file: str | None = None
    participant: Participant | None = None
    settings: IdentificationSettings = field(default_factory=lambda: IdentificationSettings())

    @property
    def best(self) -> StartResult | None:
        """Lowest tracking RMS among converged starts (None if no start converged)."""
        converged = [s for s in self.starts if s.converged]
        return min(converged, key=lambda s: s.rms_deg) if converged else None

    @property
    def similar_best(self) -> list[StartResult]:
        best = self.best
        if best is None:
            return []
        return [s for s in self.starts if s.converged
                and s.rms_deg <= best.rms_deg * (1 + SIMILAR_BEST_TOLERANCE)]

    def gain_std_percent(self) -> dict[str, float | None]:
        similar = self.similar_best
        if len(similar) < 2:
            return {n: None for n in GAIN_NAMES}
        values = np.array([[s.gains[n] for n in GAIN_NAMES] for s in similar])
        return {n: float(100 * np.std(values[:, i], ddof=1) / abs(np.mean(values[:, i])))
                for i, n in enumerate(GAIN_NAMES)}

    def to_dict(self) -> dict[str, Any]:
        best = self.best
        best_dict = None
        if best is not None:
            best_dict = best.summary() | {
                "trajectory": {"time_s": self.time_s.tolist(), "q": best.q.tolist()},
                "grf": {"time_s": self.time_s.tolist(), "forces": best.grf.tolist()},
            }
        return {
            "format": RESULT_FORMAT,
            "version": 1,
            "backend": self.backend,
            "trial": self.trial_name,
            "trial_file": self.trial_file,
            "participant": self.participant.to_dict() if self.participant else None,
            "swing_path": self.swing_path.to_dict(),
            "settings": asdict(self.settings),
            "best": best_dict,
            "starts": [s.summary() for s in self.starts],
            "similar_best": {"count": len(self.similar_best),
                             "gain_std_percent": self.gain_std_percent()},
            "truth": {"gains": self.truth["gains"], "noise_deg": self.truth.get("noise_deg"),
                      "seed": self.truth.get("seed")} if self.truth.get("gains") else None,
        }

    def save(self, path: str | os.PathLike) -> Path:
        return write_text_atomic(path, json.dumps(self.to_dict(), indent=1))


def format_identification(result: IdentificationResult) -> str:
    """The recovered gains ± their standard error from the noise alone, beside the truth
    (when the trial has one), one line per gain; or which starts failed and how."""
    best = result.best
    if best is None:
        return "no start converged: " + ", ".join(f"seed {s.seed}: {s.status}"
                                                  for s in result.starts)
    truth = (result.truth or {}).get("gains") or {}
    lines = [f"best start: seed {best.seed}, R² {best.r2:.4f}, RMS {best.rms_deg:.2f}°, "
             f"{best.iterations} iterations, {best.wall_time_s:.0f} s "
             f"({len(result.similar_best)} similar best of {len(result.starts)})"]
    for name in GAIN_NAMES:
        line = f"  {name:8s} {best.gains[name]:10.4g}"
        standard_error = best.gain_standard_errors.get(name)
        line += (f" ± {standard_error:<8.2g}" if standard_error is not None
                 else " ± on bound" if name in best.gain_standard_errors else "")
        if name in truth:
            error = 100 * (best.gains[name] - truth[name]) / abs(truth[name])
            line += f"   truth {truth[name]:10.4g}   error {error:+6.2f} %"
        lines.append(line)
    return "\n".join(lines)


def resolve_swing_path(choice: SwingPath | str, trial: Trial, model: GaitModel) -> SwingPath:
    """The swing path for ``choice`` (a path, ``"fit"``, ``"stored"`` or ``"auto"``)."""
    if isinstance(choice, SwingPath):
        return choice
    stored = trial.truth.get("swing_path")
    if choice == "stored" or (choice == "auto" and stored):
        if not stored:
            raise InputError("swing_path", "the trial stores no swing path", "fit")
        return SwingPath.from_dict(stored)
    if choice in ("fit", "auto"):
        return trial_swing_path(trial, model)
    raise InputError("swing_path", f"{choice!r} is unknown", "fit, stored or auto")


def _worker(args):
    return solve_start(*args)


def identify(
    trial: Trial,
    backend: str | Backend = "ipopt",
    starts: int = 10,
    seed: int = 0,
    workers: int = 1,
    model: GaitModel | None = None,
    swing_path: SwingPath | str = "auto",
    gain_bounds: dict[str, tuple[float, float]] | None = None,
    initial_gains: list[Gains] | None = None,
    progress: bool = False,
    settings: IdentificationSettings | None = None,
) -> IdentificationResult:
    """Identify the controller gains of ``trial`` from ``starts`` seeded random starts.

    Starts use seeds ``seed, seed + 1, …``: gains uniform within the bounds (or
    ``initial_gains[i]`` when given), states from the low-passed data with a smooth random
    perturbation. With ``workers > 1`` they run in parallel local processes.

    ``swing_path``: a :class:`SwingPath`; ``"fit"`` — the S2 fit of the trial's own swings;
    ``"stored"`` — the path stored with the trial (synthetic trials store the one their
    generator used, fitted on the participant's unperturbed gait at that speed); ``"auto"``
    (default) — stored if the trial has one, else fit.
    """
    if initial_gains is not None and len(initial_gains) != starts:
        raise InputError("initial_gains", f"has {len(initial_gains)} entries",
                         f"one per start ({starts})")
    if not 1 <= starts <= 1000:
        raise InputError("starts", f"{starts} is out of range", "1 to 1000")
    if not 1 <= workers <= 64:
        raise InputError("workers", f"{workers} is out of range", "1 to 64")
    solver = get_backend(backend) if isinstance(backend, str) else backend
    if model is None:
        model = GaitModel.from_participant(trial.participant)
    path = resolve_swing_path(swing_path, trial, model)
    seeds = [seed + i for i in range(starts)]
    results: list[StartResult] = []
    bar = _progress(starts, progress)
    chosen = initial_gains or [None] * starts
    if workers == 1:
        for s, gains in zip(seeds, chosen, strict=True):
            results.append(solve_start(trial, model, solver, path, s, gain_bounds, gains,
                                       settings))
            bar(results[-1])
    else:
        jobs = [(trial, model, solver, path, s, gain_bounds, gains, settings)
                for s, gains in zip(seeds, chosen, strict=True)]
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for result in pool.map(_worker, jobs):
                results.append(result)
                bar(result)
    return IdentificationResult(solver.name, trial.name, results, dict(trial.truth), path,
                                trial.time_s, participant=trial.participant,
                                settings=settings or IdentificationSettings())


def _progress(total: int, enabled: bool):
    if not enabled:
        return lambda result: None
    from tqdm import tqdm

    bar = tqdm(total=total, desc="identification starts", unit="start")

    def update(result: StartResult) -> None:
        bar.set_postfix_str(f"seed {result.seed}: {result.status}, RMS {result.rms_deg:.2f}°")
        bar.update()
        if bar.n == total:
            bar.close()

    return update
