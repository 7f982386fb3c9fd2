"""A reproducible gait identification NLP for comparing backends (bench and tests share it).

The problem is what :func:`pinid.identification.solve_start` solves after its stage 0: the
closed-loop collocation with the six gains free, on a synthetic trial of the reference body
(1.80 m, 75 kg, 1.2 m/s, seed 1), from x0 = the IPOPT stage-0 solution with the gains at a
fixed start: :data:`START_GAINS` (30-50 % off the truth) or :data:`NEAR_START_GAINS`
(7.5-12.5 % off). Every backend then solves the same NLP from the same x0.

It is the *paper's* formulation (:data:`FORMULATION`: one open-loop torque per node, no
contact constraints, a torque-rate prior 0.1; :data:`STRATEGY`: no fixed-gain stage) on a trial
whose open-loop torques are free per node — the problem sqp-osqp was developed on.
:func:`default_identification_benchmark` is the identification ``pinid identify`` solves
(pinid's default formulation: knotted torques, contact-phase rows; its stages solved with
IPOPT) on the trial ``pinid synth`` makes for the same body.

The 10-s synthetic trial takes about two minutes to make; it is cached as JSON in
``$PINID_BENCH_CACHE`` (default ``$TMPDIR/pinid-bench``, i.e. ``/tmp/pinid-bench``). Shorter
problems crop the first seconds of that trial.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path

import numpy as np

from backends import Backend

from .anthropometry import Participant
from .gains import Gains
from .identification import Formulation, StartStrategy, identification_problem
from .model import GaitModel
from .swing_path import SwingPath
from .trial import GaitEvents, Trial, load_trial, save_trial

PARTICIPANT = Participant(1.80, 75.0, "S1")
SPEED_MPS = 1.2
DURATION_S = 10.0
SEED = 1
# A start 30-50 % off the synthetic truth (P1 0.7, P2 0.85, Kp/Kd hip 1200/150, knee 800/120).
START_GAINS = Gains(P1=1.05, P2=0.425, Kp_hip=1800.0, Kd_hip=105.0, Kp_knee=560.0,
                    Kd_knee=168.0)
# A start 7.5-12.5 % off the truth: a quarter of START_GAINS' offsets, same signs.
NEAR_START_GAINS = Gains(P1=0.7875, P2=0.74375, Kp_hip=1350.0, Kd_hip=138.75, Kp_knee=740.0,
                         Kd_knee=132.0)

# sqp-osqp on this NLP: Gauss-Newton steps (the objective is least squares) until they
# stall, then the exact Hessian; accurate QPs, always polished; a wall-time cap; the l1 merit
# line search and the unfloored inertia correction (delta = 0 tried first) it was developed
# with: with the filter, the solve from IPOPT's optimum without its multipliers ended at the
# 500-iteration limit on the 2-s and the 10-s near-start problem; with the merit and delta >=
# 1e-9, the 10-s near-start solve ended in a higher minimum (0.3220 against IPOPT's 0.2931).
# No interior phase (it came later; the defaults have it).
SQP_OPTIONS = {"hessian": "gn-exact", "qp_eps_max": 1e-5, "qp_eps_min": 1e-8,
               "polish_below": 1e9, "max_wall_time": 900.0, "line_search": "merit",
               "direct_delta_min": 0.0, "barrier_mu_init": 0.0}

FORMULATION = Formulation(torque_knot_interval=None, contact_margin_bw=None,
                          torque_rate_weight=0.1)
STRATEGY = StartStrategy(fixed_gain_stage=False)
TRIAL_KNOT_INTERVAL = None  # the synthetic walker's open-loop torques: free per node

_CACHE: dict = {}


def cache_dir() -> Path:
    folder = os.environ.get("PINID_BENCH_CACHE") or Path(tempfile.gettempdir()) / "pinid-bench"
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    return path


def reference_model() -> GaitModel:
    if "model" not in _CACHE:
        _CACHE["model"] = GaitModel.from_participant(PARTICIPANT)
    return _CACHE["model"]


def _synthetic_trial(key: str, filename: str, progress: bool, **options) -> Trial:
    """The 10-s synthetic trial of the reference body made with ``options`` (made once, then
    read from ``filename`` in the cache folder)."""
    if key in _CACHE:
        return _CACHE[key]
    path = cache_dir() / filename
    if path.exists():
        trial = load_trial(path)
    else:
        from .synthetic import make_synthetic_trial

        if progress:
            print(f"making the {DURATION_S:.0f}-s synthetic trial (cached in {path}) ...",
                  flush=True)
        trial = make_synthetic_trial(reference_model(), PARTICIPANT, SPEED_MPS, DURATION_S,
                                     seed=SEED, progress=progress, **options).trial
        save_trial(trial, path)
    _CACHE[key] = trial
    return trial


def reference_trial(progress: bool = False) -> Trial:
    """The 10-s synthetic trial (made once, then read from the cache folder)."""
    # The name carries what shapes the trial, so a cache made by an older generator is not reused.
    return _synthetic_trial("trial", f"synthetic_S1_{SPEED_MPS:.1f}mps_{DURATION_S:.0f}s_seed"
                            f"{SEED}_knots{TRIAL_KNOT_INTERVAL}.json", progress,
                            torque_knot_interval=TRIAL_KNOT_INTERVAL)


def solve_time_split(result) -> dict[str, float]:
    """A timed IPOPT solve's wall time (s) split into building the solver, evaluating the
    functions and IPOPT's own work (mostly the linear solver); needs CasADi's ``record_time``."""
    solve_s = float(result.stats.get("t_wall_total", result.wall_time_s))
    evaluations = sum(v for k, v in result.stats.items() if k.startswith("t_wall_nlp_"))
    return {"build": result.wall_time_s - solve_s, "evaluations": evaluations,
            "ipopt": solve_s - evaluations}


class TimedBackend(Backend):
    """Forwards to an IPOPT backend ``inner`` with CasADi's timers on and appends each solve's
    iterations, wall time, :func:`solve_time_split` and IPOPT status to ``solves``, tagged
    ``tag``."""

    def __init__(self, inner, solves: list[dict], tag: str = ""):
        self.inner, self.solves, self.tag = inner, solves, tag
        self.inner.casadi_options["record_time"] = True
        self.name = inner.name

    def solve(self, nlp, x0=None, lam_g0=None, lam_x0=None):
        result = self.inner.solve(nlp, x0, lam_g0, lam_x0)
        self.solves.append({"iterations": result.iterations, "wall": result.wall_time_s,
                            **solve_time_split(result), "tag": self.tag,
                            "status": str(result.stats.get("return_status", result.status))})
        return result


def crop_trial(trial: Trial, seconds: float) -> Trial:
    """The first ``seconds`` of ``trial`` (nodes and gait events inside that window)."""
    end = trial.time_s[0] + seconds + 1e-9
    keep = trial.time_s <= end
    events = {side: GaitEvents(e.heel_strike_s[e.heel_strike_s <= end],
                               e.toe_off_s[e.toe_off_s <= end])
              for side, e in trial.events.items()}
    return dataclasses.replace(trial, time_s=trial.time_s[keep], q=trial.q[keep],
                               belt_speed_mps=trial.belt_speed_mps[keep], events=events,
                               name=f"{trial.name}_{seconds:g}s")


def _staged_problem(key: tuple, trial: Trial, seconds: float, start_gains: Gains, **posed):
    """The identification problem of ``trial``'s first ``seconds`` from ``start_gains``, its
    stages solved with IPOPT (``posed``: formulation and strategy); cached under ``key``."""
    if key not in _CACHE:
        if seconds < trial.duration_s - 1e-9:
            trial = crop_trial(trial, seconds)
        path = SwingPath.from_dict(trial.truth["swing_path"])
        problem, _, _ = identification_problem(trial, reference_model(), path, seed=SEED,
                                               initial_gains=start_gains, backend="ipopt",
                                               **posed)
        _CACHE[key] = problem
    return _CACHE[key]


def identification_benchmark(seconds: float = DURATION_S, progress: bool = False,
                             start_gains: Gains = START_GAINS):
    """The closed-loop identification problem (free gains) on the first ``seconds`` of the
    reference trial, its x0 the IPOPT stage-0 solution with the gains at ``start_gains``;
    cached per duration and start. Returns a ClosedLoopProblem (``.nlp`` has x0)."""
    return _staged_problem(("problem", float(seconds), tuple(start_gains.to_array())),
                           reference_trial(progress), seconds, start_gains,
                           formulation=FORMULATION, strategy=STRATEGY)


def default_trial(progress: bool = False) -> Trial:
    """The 10-s trial of the reference body as ``pinid synth`` makes it (its default torque
    knots; the trial ``bench/identify.py`` uses, from the same cache file)."""
    return _synthetic_trial("default_trial", f"identify_S1_1.80m_75kg_{SPEED_MPS:.1f}mps_"
                            f"{DURATION_S:.0f}s_seed{SEED}.json", progress)


def default_identification_benchmark(seconds: float = DURATION_S, progress: bool = False,
                                     start_gains: Gains = START_GAINS):
    """The identification ``pinid identify`` solves (pinid's default formulation and start
    strategy) on the first ``seconds`` of :func:`default_trial`, its x0 a user's start: the
    stages (open-loop fit, closed loop with the gains held at ``start_gains``) solved with
    IPOPT. Cached per duration and start. Returns a ClosedLoopProblem."""
    return _staged_problem(("default", float(seconds), tuple(start_gains.to_array())),
                           default_trial(progress), seconds, start_gains)


def gains_of(problem, x) -> np.ndarray:
    """The six gains (physical units) of a solution ``x`` of ``problem``."""
    return np.asarray(problem.unpack(x)["gains"], float).ravel()
