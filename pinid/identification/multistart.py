"""The multi-start identification: one seeded start (:func:`solve_start`) and many
(:func:`identify`), in parallel local processes on request, with a progress bar."""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from backends import Backend, shared_solvers

from ..errors import InputError
from ..gains import GAIN_NAMES, Gains
from ..model import GaitModel
from ..swing_path import SwingPath
from ..trial import Trial
from .backend import identification_backend
from .diagnostics import gains_on_bound, joint_rms_deg, noise_level_deg
from .formulation import FIRST_SEED, LEG_ROWS, Formulation
from .problem import check_trial, resolve_swing_path
from .result import IdentificationResult, StartResult, fit_metrics
from .start import StartStrategy, draw_gains, identification_problem, releasable, released_gains
from .uncertainty import gain_standard_errors


def _contact_forces(model: GaitModel, q: np.ndarray, v: np.ndarray, belt_speed_mps) -> np.ndarray:
    """Contact forces (8 × N, N) along a solution (q, v: 9 × N)."""
    return np.column_stack([np.array(model.contact_forces(q[:, k], v[:, k], belt_speed_mps[k])
                                     ).ravel(order="F") for k in range(q.shape[1])])


def solve_start(trial: Trial, model: GaitModel, swing_path: SwingPath, seed: int,
                initial_gains: Gains | None = None, formulation: Formulation | None = None,
                strategy: StartStrategy | None = None,
                backend: str | Backend = "ipopt") -> StartResult:
    """One identification solve from a seeded start (:func:`identification_problem`, same
    arguments), its stages and the identification on ``backend``; never raises on solver
    failure."""
    check_trial(trial)
    formulation = formulation or Formulation()
    solver = identification_backend(backend)
    given = initial_gains
    if initial_gains is None:  # the draw identification_problem makes from the same seed
        initial_gains = draw_gains(np.random.default_rng(seed), formulation.gain_bounds)
    start = time.perf_counter()
    try:
        problem, initial_gains, iterations = identification_problem(
            trial, model, swing_path, seed, given, formulation, strategy, solver)
        result = solver.solve(problem.nlp)
        problem, result, iterations = _released(problem, result, iterations, formulation,
                                                solver)
    except Exception as error:  # noqa: BLE001 - a failed start is recorded, never fatal
        return StartResult(seed, "failed", float("nan"), {}, initial_gains.to_dict(),
                           float("nan"), float("nan"), 0, time.perf_counter() - start,
                           f"{type(error).__name__}: {error}")
    values = problem.unpack(result.x)
    q = values["q"]
    identified, measured = q[list(LEG_ROWS)].T, trial.q[:, list(LEG_ROWS)]
    r2, rms, per_joint = fit_metrics(identified, measured)
    grf = _contact_forces(model, q, values["v"], trial.belt_speed_mps)
    gains = Gains.from_array(values["gains"]).to_dict()
    on_bound = gains_on_bound(gains, formulation.final_gain_bounds)
    standard_errors: dict[str, float | None] = {}
    if result.converged:
        try:  # the gains on a bound held there: their linearised errors mean nothing
            standard_errors = gain_standard_errors(problem, result.x, rms,
                                                   on_bound=tuple(on_bound))
        except Exception:  # noqa: BLE001 - e.g. a singular KKT matrix: only the error bars
            standard_errors = {n: None for n in GAIN_NAMES}  # are lost, never the start
    return StartResult(seed, result.status.value, float(result.objective), gains,
                       initial_gains.to_dict(), rms, r2, iterations + result.iterations,
                       time.perf_counter() - start,
                       result.message, per_joint, q.T, grf.T,
                       gain_standard_errors=standard_errors,
                       rms_per_joint_deg=joint_rms_deg(identified, measured),
                       gains_on_bound=on_bound)


def _released(problem, result, iterations: int, formulation: Formulation, solver: Backend):
    """(problem, result, iterations before ``result``'s) after the release of the gains held
    on a bound that ``formulation.released_gain_bounds`` widens: solved again from ``result``
    within the released bounds, kept unless that solve fails."""
    if not result.converged:
        return problem, result, iterations
    gains = Gains.from_array(problem.unpack(result.x)["gains"]).to_dict()
    if not releasable(gains, formulation.gain_bounds, formulation.released_gain_bounds):
        return problem, result, iterations
    wider = released_gains(problem, result.x, formulation.released_gain_bounds)
    again = solver.solve(wider.nlp)
    if again.status.value not in ("converged", "iteration_limit") or not np.isfinite(
            again.objective):
        return problem, result, iterations + again.iterations
    return wider, again, iterations + result.iterations


def _worker(args):
    return solve_start(*args)


STARTS_FROM = ("informed", "random", "truth")
"""Where :func:`identify` takes its start gains from when none are given."""
START_SPREAD: dict[str, float] = {"P1": 0.0, "P2": 0.0, "Kp_hip": 0.25, "Kd_hip": 0.25,
                                  "Kp_knee": 0.25, "Kd_knee": 0.25}
"""Relative log-normal spread of the starts perturbed around the informed estimate or the truth:
the copies keep P1, P2 at the centre and vary the PD gains, which the data estimate least.
The NLP corrects an informed P1, P2 tens of percent off the truth, but copies that also move
P1, P2 by a few percent can leave the truth's basin, while the same PD draws with P1, P2 kept
stay in it (``bench/basins.py`` measures both)."""


def perturbed_gains(centre: Gains, count: int, seed: int,
                    bounds: dict[str, tuple[float, float]]) -> list[Gains]:
    """``centre`` and ``count − 1`` copies perturbed by :data:`START_SPREAD`, within
    ``bounds`` (reproducible for a seed)."""
    rng = np.random.default_rng(seed)
    chosen = [centre]
    for _ in range(count - 1):  # a draw for every gain: a spread of 0 keeps the others' draws
        chosen.append(Gains(**{n: float(np.clip(getattr(centre, n) * np.exp(
            START_SPREAD[n] * rng.standard_normal()), *bounds[n])) for n in GAIN_NAMES}))
    return chosen


def start_gains(trial: Trial, model: GaitModel, swing_path: SwingPath, starts: int, seed: int,
                starts_from: str, formulation: Formulation
                ) -> tuple[list[Gains] | None, dict[str, Any] | None]:
    """(start gains per start, or None for seeded uniform draws; the informed summary).

    ``informed``: the first start at the data-driven estimate
    (:func:`~pinid.identification.informed.informed_gains`), the others perturbed around it
    (:func:`perturbed_gains`); ``truth``: the same around a synthetic trial's true gains;
    ``random``: the paper's protocol, uniform within the bounds (None here: each start draws
    from its seed).
    """
    if starts_from not in STARTS_FROM:
        raise InputError("starts_from", f"{starts_from!r} is unknown", ", ".join(STARTS_FROM))
    if starts_from == "random":
        return None, None
    summary = None
    if starts_from == "truth":
        truth = (trial.truth or {}).get("gains")
        if not truth:
            raise InputError("starts_from", "is 'truth' but the trial stores no true gains",
                             "informed or random, or a synthetic trial")
        centre = Gains.from_dict(truth)
    else:
        from .informed import informed_gains

        estimate = informed_gains(trial, model, swing_path,
                                  gain_bounds=formulation.gain_bounds)
        centre, summary = estimate.gains, estimate.summary()
    return perturbed_gains(centre, starts, seed, formulation.gain_bounds), summary


def identify(
    trial: Trial,
    *,
    backend: str | Backend = "ipopt",
    starts: int = 10,
    seed: int = FIRST_SEED,
    workers: int = 1,
    model: GaitModel | None = None,
    swing_path: SwingPath | str = "auto",
    initial_gains: list[Gains] | None = None,
    progress: bool = False,
    formulation: Formulation | None = None,
    strategy: StartStrategy | None = None,
    starts_from: str = "informed",
) -> IdentificationResult:
    """Identify the controller gains of ``trial`` from ``starts`` seeded starts.

    Every argument after ``trial`` is keyword-only. Starts use seeds ``seed, seed + 1, …``
    (default :data:`~pinid.identification.formulation.FIRST_SEED`, as ``pinid identify``);
    their gains are ``initial_gains[i]`` when given, else chosen by ``starts_from``
    (:func:`start_gains`: the informed estimate and perturbed copies by default, ``"random"``
    for the paper's uniform draws within the bounds, ``"truth"`` on synthetic trials); states
    from the low-passed data with a smooth random perturbation, prepared by ``strategy``
    (:class:`StartStrategy`) and solved as ``formulation`` (:class:`Formulation`) says. With
    ``workers > 1`` they run in parallel local processes.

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
    formulation = formulation or Formulation()
    strategy = strategy or StartStrategy()
    solver = identification_backend(backend)
    if model is None:
        model = GaitModel.from_participant(trial.participant)
    path = resolve_swing_path(swing_path, trial, model)
    informed = None
    if initial_gains is None:
        initial_gains, informed = start_gains(trial, model, path, starts, seed, starts_from,
                                              formulation)
    else:
        starts_from = "given"
    jobs = [(trial, model, path, seed + i, gains, formulation, strategy, solver)
            for i, gains in enumerate(initial_gains or [None] * starts)]
    results: list[StartResult] = []
    bar = _progress(starts, progress)
    # The starts share their stages' built solvers (backends.cache): built by the first start
    # in each process, freed here, since no other trial has their structure.
    try:
        if workers == 1:
            for job in jobs:
                results.append(solve_start(*job))
                bar(results[-1])
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for result in pool.map(_worker, jobs):
                    results.append(result)
                    bar(result)
    finally:
        shared_solvers.clear()
    return IdentificationResult(solver.name, trial.name, results, dict(trial.truth), path,
                                trial.time_s, participant=trial.participant,
                                formulation=formulation, strategy=strategy,
                                starts_from=starts_from, informed=informed,
                                data_noise_deg=noise_level_deg(trial.q[:, list(LEG_ROWS)]))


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
