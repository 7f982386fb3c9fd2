"""Identification cost: one 10-s, 50 Hz start under pinid 0.1's configuration (every solve to
tol) and today's default (the acceptable stop and its polish), and time per iteration against
node count.

    python bench/identify.py [--trial TRIAL.json] [--configs full default] [--iterations 25]
        [--no-scaling | --sizes 101 251 501 1001]

Without ``--trial`` it makes (and caches in ``$PINID_BENCH_CACHE``, default
``/tmp/pinid-bench``) a synthetic 10-s trial: 1.80 m, 75 kg, 1.2 m/s, 0.5° noise, seed 1. The
reference start is pinid's default first start: the informed gains, seed 1, the three stages
(open-loop fit, fixed-gain closed loop, identification). Configurations:

- ``full``: pinid 0.1's configuration: every stage solved to IPOPT's ``tol`` in one solve
  (``identification_backend("ipopt", acceptable_stop=False, separable=False,
  mumps_pivot_order=7, reuse_freed_memory=False)``), the derivatives generated from the
  flattened graph, MUMPS's automatic ordering, the allocator's defaults (a process-wide
  setting, so ``full`` runs first);
- ``default``: ``identification_backend("ipopt")``, each solve stopped at IPOPT's acceptable
  level (:data:`pinid.identification.ACCEPTABLE_STOP`), then polished to ``tol`` warm-started
  from there; the dynamics' derivatives node by node and compiled (:mod:`backends.separable`;
  the first run on a body compiles them, later runs load them from the disk cache), MUMPS's
  approximate-minimum-fill ordering (:data:`pinid.closed_loop.IPOPT_OPTIONS`), freed memory
  kept for the next factorisation (:mod:`backends.process`);
- ``plain``: the default with the allocator's defaults (``reuse_freed_memory=False``;
  process-wide, so it runs before ``default`` and ``cold``);
- ``cold``: the default with an empty disk cache of compiled node functions (what the first
  identification on a body costs; ``default`` after it loads them).

Printed per configuration and stage: iterations, wall time, and its split into building the
solver, evaluating the functions and IPOPT's own work (mostly the linear solver, MUMPS); then
each configuration's gains, their differences in the standard errors expected at the truth, the
RMS, and the wall-time ratio against the first configuration, all measured in this run.

The scaling runs take 101, 251 and 501 nodes (2, 5 and 10 s at 50 Hz) and 1001 (the 10 s
resampled to 100 Hz), or ``--sizes``. Each size's identification NLP is posed from its own
start (informed gains, seed 1, the preparatory stages solved with the default backend, as a
user's start does), and ``--iterations`` IPOPT iterations of it are timed (CasADi's
``t_wall_total``: evaluations and linear algebra, the build not counted), the node derivatives
compiled at every size (``compile_nodes=True``). Each size is solved three times from the same
point (the same iterates); the fastest is kept, the one least disturbed by other jobs on the
machine. The slope is the least-squares fit of log(time per iteration) against log(nodes).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid

from backends import shared_solvers  # noqa: E402
from backends.polish import PolishedBackend  # noqa: E402
from pinid import Participant  # noqa: E402
from pinid.benchmark import TimedBackend, cache_dir, crop_trial  # noqa: E402
from pinid.gains import GAIN_NAMES  # noqa: E402
from pinid.identification import (  # noqa: E402
    expected_standard_errors,
    identification_backend,
    identification_problem,
    solve_start,
)
from pinid.identification.informed import informed_gains  # noqa: E402
from pinid.model import GaitModel  # noqa: E402
from pinid.swing_path import SwingPath  # noqa: E402
from pinid.synthetic import make_synthetic_trial  # noqa: E402
from pinid.trial import load_trial, save_trial  # noqa: E402

CONFIGS = {
    "full": ("every stage to IPOPT's tol in one solve, derivatives of the flat graph",
             lambda: identification_backend("ipopt", acceptable_stop=False, separable=False,
                                            mumps_pivot_order=7, reuse_freed_memory=False)),
    "plain": ("the default with the allocator's defaults",
              lambda: identification_backend("ipopt", reuse_freed_memory=False)),
    "cold": ("the default, its node derivatives compiled anew (an empty disk cache)",
             lambda: identification_backend("ipopt")),
    "default": ("IPOPT's acceptable level, then polished to tol (default)",
                lambda: identification_backend("ipopt")),
}
PROCESS_DEFAULTS = {"full", "plain"}
"""Configurations that keep the process's allocator defaults (backends.process)."""
STAGES = ("open-loop fit", "fixed gains", "identification")
SIZES = (101, 251, 501, 1001)
"""Node counts of the scaling runs: 2, 5 and 10 s at 50 Hz, the 10 s at 100 Hz."""


def timed(backend, solves: list[dict]):
    """``backend`` with every IPOPT solve timed into ``solves`` (both solves of a polish)."""
    if isinstance(backend, PolishedBackend):
        backend.early = TimedBackend(backend.early, solves, "early")
        backend.polish = TimedBackend(backend.polish, solves, "polish")
        return backend
    return TimedBackend(backend, solves)


def reference_trial(path: Path | None):
    if path is not None:
        return load_trial(path)
    cached = cache_dir() / "identify_S1_1.80m_75kg_1.2mps_10s_seed1.json"
    if cached.exists():
        return load_trial(cached)
    print("making a 10-s synthetic trial ...", flush=True)
    participant = Participant(1.80, 75.0, "S1")
    trial = make_synthetic_trial(GaitModel.from_participant(participant), participant, 1.2,
                                 10.0, seed=1).trial
    save_trial(trial, cached)
    return trial


def resample(trial, nodes: int):
    """``trial`` with ``nodes`` nodes: its first (nodes − 1) / 50 s at 50 Hz up to its length,
    then its whole length resampled (trials are 20–200 Hz)."""
    seconds = (nodes - 1) / 50.0
    if seconds < trial.time_s[-1] - trial.time_s[0] - 1e-9:
        return crop_trial(trial, seconds)
    time_s = np.linspace(trial.time_s[0], trial.time_s[-1], nodes)
    q = np.column_stack([np.interp(time_s, trial.time_s, c) for c in trial.q.T])
    belt = np.interp(time_s, trial.time_s, trial.belt_speed_mps)
    return dataclasses.replace(trial, time_s=time_s, q=q, belt_speed_mps=belt)


def compare_configs(trial, model, path, names: list[str]) -> None:
    plain = [name in PROCESS_DEFAULTS for name in names]
    if plain != sorted(plain, reverse=True):
        raise SystemExit(f"--configs: {', '.join(sorted(PROCESS_DEFAULTS))} must come before the "
                         "others (the default's allocator setting is process-wide "
                         "and would carry over)")
    start_gains = informed_gains(trial, model, path).gains
    expected = expected_standard_errors(trial, model)
    runs = {}
    for name in names:
        label, make = CONFIGS[name]
        solves: list[dict] = []
        saved = os.environ.get("BACKENDS_CACHE_DIR")
        if name == "cold":
            os.environ["BACKENDS_CACHE_DIR"] = tempfile.mkdtemp(prefix="pinid-bench-cold-")
        backend = timed(make(), solves)
        result = solve_start(trial, model, path, seed=1, initial_gains=start_gains,
                             backend=backend)
        if saved is None:
            os.environ.pop("BACKENDS_CACHE_DIR", None)
        else:
            os.environ["BACKENDS_CACHE_DIR"] = saved
        runs[name] = result
        shared_solvers.clear()  # the next configuration builds its own (2 GB each at 10 s)
        print(f"\n{name}: {label}: {result.status}, {result.iterations} iterations, "
              f"{result.wall_time_s:.1f} s, RMS {result.rms_deg:.4f}°")
        print(f"  {'stage':22s} {'iterations':>10s} {'wall s':>8s} {'build s':>8s} "
              f"{'evals s':>8s} {'IPOPT s':>8s} {'ms/it (evals+IPOPT)':>20s}")
        stage = -1
        for solve in solves:
            stage += solve["tag"] != "polish"  # a polish belongs to the stage before it
            label = f"{STAGES[min(stage, 2)]}{' polish' if solve['tag'] == 'polish' else ''}"
            per_iteration = 1e3 * (solve["evaluations"] + solve["ipopt"]) / max(
                solve["iterations"], 1)
            print(f"  {label:22s} {solve['iterations']:10d} {solve['wall']:8.1f} "
                  f"{solve['build']:8.1f} {solve['evaluations']:8.1f} {solve['ipopt']:8.1f} "
                  f"{per_iteration:20.0f}  {solve['status']}")
        print("  gains: " + ", ".join(f"{n} {result.gains.get(n, float('nan')):.4g}"
                                      for n in GAIN_NAMES), flush=True)
    reference = names[0]
    for name in names[1:]:
        a, b = runs[reference], runs[name]
        shifts = {n: (b.gains[n] - a.gains[n]) / expected[n] for n in GAIN_NAMES
                  if expected.get(n) and n in a.gains and n in b.gains}
        print(f"\n{name} against {reference}: wall time {a.wall_time_s / b.wall_time_s:.2f}x "
              f"faster ({a.wall_time_s:.1f} s / {b.wall_time_s:.1f} s), iterations "
              f"{a.iterations} / {b.iterations}, RMS {100 * (b.rms_deg / a.rms_deg - 1):+.2f} %, "
              "gains moved by (expected standard errors) "
              + ", ".join(f"{n} {s:+.2f}" for n, s in shifts.items()))


def scaling(trial, model, path, iterations: int, repeats: int = 3,
            sizes: tuple[int, ...] = SIZES) -> None:
    print(f"\n{'nodes':>6s} {'iterations':>10s} {'solve s':>8s} {'evals s':>8s} "
          f"{'ms/iteration':>12s}  (fastest of {repeats} solves; all, ms/iteration)")
    per_iteration = []
    # One configuration at every size: the node derivatives compiled even below the default's
    # 300-node threshold.
    limited = identification_backend("ipopt", acceptable_stop=False, max_iter=iterations,
                                     compile_nodes=True, casadi_options={"record_time": True})
    for nodes in sizes:
        sized = resample(trial, nodes)
        gains = informed_gains(sized, model, path).gains
        problem, _, _ = identification_problem(sized, model, path, seed=1, initial_gains=gains)
        runs = []
        for _ in range(repeats):
            run = limited.solve(problem.nlp)
            if "t_wall_total" not in run.stats:
                raise SystemExit(f"{nodes} nodes: IPOPT did not run ({run.message})")
            evaluations = sum(float(value) for key, value in run.stats.items()
                              if key.startswith("t_wall_nlp_"))
            runs.append((float(run.stats["t_wall_total"]), evaluations, run.iterations))
        solve_s, evaluations, count = min(runs)
        per_iteration.append(solve_s / max(count, 1))
        every = ", ".join(f"{1e3 * r[0] / max(r[2], 1):.1f}" for r in runs)
        print(f"{nodes:6d} {count:10d} {solve_s:8.2f} {evaluations:8.2f} "
              f"{1e3 * per_iteration[-1]:12.1f}  ({every})", flush=True)
    slope = np.polyfit(np.log(sizes), np.log(per_iteration), 1)[0]
    print(f"\nlog-log slope of time per iteration against nodes: {slope:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trial", type=Path, help="a 10-s synthetic trial (made if absent)")
    parser.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS),
                        help="configurations of the reference start (the first is the reference)")
    parser.add_argument("--iterations", type=int, default=25,
                        help="IPOPT iterations timed per size in the scaling runs")
    parser.add_argument("--no-scaling", action="store_true", help="skip the scaling runs")
    parser.add_argument("--sizes", nargs="+", type=int, default=list(SIZES),
                        help="node counts of the scaling runs (at least two, each from 101)")
    args = parser.parse_args()
    if len(set(args.sizes)) < 2 or min(args.sizes) < 101:
        parser.error(f"--sizes: {' '.join(map(str, args.sizes))} is not two or more "
                     "distinct counts from 101 (2 s at 50 Hz)")
    trial = reference_trial(args.trial)
    model = GaitModel.from_participant(trial.participant)
    path = SwingPath.from_dict(trial.truth["swing_path"])
    print(f"reference start: {trial.name}, {len(trial.time_s)} nodes, informed gains, seed 1")
    compare_configs(trial, model, path, args.configs)
    if not args.no_scaling:
        scaling(trial, model, path, args.iterations, sizes=tuple(args.sizes))


if __name__ == "__main__":
    main()
