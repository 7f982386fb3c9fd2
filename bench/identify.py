"""Identification cost: one 10-s, 50 Hz solve, and time per iteration against node count.

    python bench/identify.py [--trial TRIAL.json] [--iterations 25]

Without ``--trial`` it first makes a synthetic 10-s trial (1.80 m, 75 kg, 1.2 m/s). The
scaling runs resample that trial to 101, 251, 501 and 1001 nodes (10, 25, 50 and 100 Hz),
pose each size's identification NLP (its staged start limited to the same iteration count)
and run a fixed number of IPOPT iterations on it. Time per iteration is the solve's own wall
time (CasADi's ``t_wall_total``: evaluations and IPOPT's linear algebra); building the solver
(expanding the graph, generating derivatives) is printed beside it, not counted. The slope is
the least-squares fit of log(time per iteration) against log(nodes), all measured in this run.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from backends import get_backend  # noqa: E402
from pinid import Participant  # noqa: E402
from pinid.identification import identification_problem, solve_start  # noqa: E402
from pinid.model import GaitModel  # noqa: E402
from pinid.swing_path import SwingPath  # noqa: E402
from pinid.synthetic import make_synthetic_trial  # noqa: E402
from pinid.trial import load_trial  # noqa: E402


def resample(trial, nodes: int):
    time_s = np.linspace(trial.time_s[0], trial.time_s[-1], nodes)
    q = np.column_stack([np.interp(time_s, trial.time_s, c) for c in trial.q.T])
    belt = np.interp(time_s, trial.time_s, trial.belt_speed_mps)
    return dataclasses.replace(trial, time_s=time_s, q=q, belt_speed_mps=belt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trial", type=Path, help="a 10-s synthetic trial (made if absent)")
    parser.add_argument("--iterations", type=int, default=25,
                        help="IPOPT iterations timed per size in the scaling runs")
    args = parser.parse_args()
    participant = Participant(1.80, 75.0, "S1")
    model = GaitModel.from_participant(participant)
    if args.trial:
        trial = load_trial(args.trial)
    else:
        print("making a 10-s synthetic trial ...", flush=True)
        trial = make_synthetic_trial(model, participant, 1.2, 10.0, seed=1).trial
    path = SwingPath.from_dict(trial.truth["swing_path"])

    result = solve_start(trial, model, path, seed=1, backend="ipopt")
    print(f"10-s identification (whole staged start, builds included), "
          f"{len(trial.time_s)} nodes, IPOPT: {result.status}, "
          f"{result.iterations} iterations, {result.wall_time_s:.1f} s "
          f"({result.wall_time_s / max(result.iterations, 1):.3f} s/iteration)")

    print(f"\n{'nodes':>6s} {'iterations':>10s} {'solve s':>8s} {'build s':>8s} "
          f"{'s/iteration':>12s}")
    sizes, per_iteration = [101, 251, 501, 1001], []
    # record_time: CasADi reports the solve's own wall time (t_wall_total), without the build
    limited = get_backend("ipopt", max_iter=args.iterations,
                          casadi_options={"record_time": True})
    for nodes in sizes:
        problem, _, _ = identification_problem(resample(trial, nodes), model, path, seed=1,
                                               backend=limited)
        start = time.perf_counter()
        run = limited.solve(problem.nlp)
        wall = time.perf_counter() - start
        if "t_wall_total" not in run.stats:
            raise SystemExit(f"{nodes} nodes: IPOPT did not run ({run.message})")
        solve_s = float(run.stats["t_wall_total"])
        per_iteration.append(solve_s / max(run.iterations, 1))
        print(f"{nodes:6d} {run.iterations:10d} {solve_s:8.2f} {wall - solve_s:8.2f} "
              f"{per_iteration[-1]:12.4f}", flush=True)
    slope = np.polyfit(np.log(sizes), np.log(per_iteration), 1)[0]
    print(f"\nlog-log slope of time per iteration against nodes: {slope:.2f}")


if __name__ == "__main__":
    main()
