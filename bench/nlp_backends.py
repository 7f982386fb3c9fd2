"""Benchmark every available backend on a set of NLPs.

    PYTHONPATH=. python bench/nlp_backends.py                 # cart-pole N = 100, 400, 1000 and
                                                          # the 10-s gait identification
                                                          # from two starts
    PYTHONPATH=. python bench/nlp_backends.py --problems cartpole --nodes 100 400
    PYTHONPATH=. python bench/nlp_backends.py --problems gait-id --nodes 2 10

Problems are registered in ``PROBLEMS`` as ``name -> (callable(size) -> NLP, default sizes)``
with :func:`register_problem`.  ``cartpole``: size = nodes; ``cartpole-stagewise``: the same
in FATROP's stage-wise form (the next state a control of the stage before; the only form
``fatrop`` accepts).  ``gait-id``: size = trial
seconds (50 nodes per second; 10 s = 501 nodes), the closed-loop identification NLP of
:mod:`pinid.benchmark` (free gains, x0 = IPOPT stage-0 solution with the gains 30-50 % off the
truth; sqp-osqp with its defaults, capped at 900 s); ``gait-id-near``: the same with the
gains 7.5-12.5 % off (sqp-osqp with :data:`pinid.benchmark.SQP_OPTIONS`, the configuration
of the slow tests on this formulation); ``gait-id-default``: the
identification ``pinid identify`` solves (pinid's default formulation: torque knots,
contact-phase rows) on the 10-s trial ``pinid synth`` makes, from a user's start (the stages
solved with IPOPT, the gains 30-50 % off), IPOPT with pinid's options, sqp-osqp with its
defaults; their
synthetic trial is made once (about two minutes) and cached in ``$PINID_BENCH_CACHE``.
Each (problem, size, backend) is solved once to build/cache the solver, then timed over
``--repeat`` solves (best wall time is reported; the first, cold, solve is shown too).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid

from backends import NLP, available_backends, get_backend  # noqa: E402
from backends import problems as P  # noqa: E402

PROBLEMS: dict[str, tuple[Callable[[int], NLP], tuple[int, ...]]] = {}
PROBLEM_OPTIONS: dict[str, dict[str, dict]] = {}


def register_problem(name: str, make: Callable[[int], NLP], sizes: Sequence[int],
                     options: dict[str, dict] | None = None) -> None:
    """Add a problem family: ``make(size)`` returns an NLP; ``options`` maps backend names
    to the options used for this family (printed with the table; ``--options`` overrides)."""
    PROBLEMS[name] = (make, tuple(sizes))
    PROBLEM_OPTIONS[name] = dict(options or {})


register_problem("cartpole", lambda N: P.cartpole_swingup(N).nlp, (100, 400, 1000))
register_problem("cartpole-stagewise", lambda N: P.cartpole_swingup_stagewise(N).nlp,
                 (100, 400, 1000))


def _identification(seconds: int, near: bool = False) -> NLP:
    from pinid.benchmark import NEAR_START_GAINS, START_GAINS, identification_benchmark

    start = NEAR_START_GAINS if near else START_GAINS
    return identification_benchmark(float(seconds), progress=True, start_gains=start).nlp


def _gait_sqp_options() -> dict:
    from pinid.benchmark import SQP_OPTIONS

    return dict(SQP_OPTIONS)


def _default_identification(seconds: int) -> NLP:
    from pinid.benchmark import START_GAINS, default_identification_benchmark

    return default_identification_benchmark(float(seconds), progress=True,
                                            start_gains=START_GAINS).nlp


register_problem("gait-id", _identification, (10,), {"sqp-osqp": {"max_wall_time": 900.0}})
def _ipopt_identification_options() -> dict:
    from pinid.closed_loop import IPOPT_OPTIONS

    return dict(IPOPT_OPTIONS)


register_problem("gait-id-default", _default_identification, (10,),
                 {"ipopt": _ipopt_identification_options()})
register_problem("gait-id-near", lambda s: _identification(s, near=True), (10,),
                 {"sqp-osqp": _gait_sqp_options()})


def run(problems, backends, repeat=1, sizes=None, options=None):
    rows = []
    for pname in problems:
        make, default_sizes = PROBLEMS[pname]
        for size in sizes or default_sizes:
            nlp = make(size)
            ref_time = None
            for bname in backends:
                opts = {**PROBLEM_OPTIONS.get(pname, {}).get(bname, {}),
                        **(options or {}).get(bname, {})}
                b = get_backend(bname, **opts)
                t0 = time.perf_counter()
                res = b.solve(nlp)
                cold = time.perf_counter() - t0
                best = res
                for _ in range(repeat):
                    r = b.solve(nlp)
                    if r.wall_time_s < best.wall_time_s or best is res:
                        best = r
                if bname == "ipopt":
                    ref_time = best.wall_time_s
                prof = best.stats.get("profile", {}) if best.stats else {}
                st = best.status.value + ("*" if best.converged
                                          and "acceptable" in best.message.lower() else "")
                rows.append(dict(problem=pname, size=size, n=nlp.n, m=nlp.m, backend=bname,
                                 status=st, iters=best.iterations,
                                 time=best.wall_time_s, cold=cold, objective=best.objective,
                                 viol=best.constraint_violation, profile=prof,
                                 ratio=None))
            ref_f = next((r["objective"] for r in rows if r["problem"] == pname
                          and r["size"] == size and r["backend"] == "ipopt"), None)
            for r in rows:
                if r["problem"] == pname and r["size"] == size and ref_time:
                    r["ratio"] = r["time"] / ref_time
                if r["problem"] == pname and r["size"] == size and ref_f:
                    r["rel_f"] = abs(r["objective"] - ref_f) / abs(ref_f)
    return rows


def print_table(rows):
    hdr = (f"{'problem':12s} {'N':>5s} {'n':>6s} {'m':>6s} {'backend':10s} {'status':16s} "
           f"{'iter':>5s} {'time[s]':>9s} {'cold[s]':>9s} {'objective':>18s} {'viol':>8s} "
           f"{'x ipopt':>8s} {'rel f':>8s}")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        ratio = f"{r['ratio']:8.2f}" if r["ratio"] is not None else f"{'-':>8s}"
        rel = f"{r['rel_f']:8.1e}" if r.get("rel_f") is not None else f"{'-':>8s}"
        print(f"{r['problem'][:12]:12s} {r['size']:5d} {r['n']:6d} {r['m']:6d} "
              f"{r['backend']:10s} {r['status']:16s} {r['iters']:5d} {r['time']:9.4f} "
              f"{r['cold']:9.4f} {r['objective']:18.10f} {r['viol']:8.1e} {ratio} {rel}")
    if any(r["status"].endswith("*") for r in rows):
        print("* converged to the acceptable level only (tol not reached; see Result.message)")
    prof_rows = [r for r in rows if r["profile"]]
    if prof_rows:
        print("\nsqp-osqp time split [s] (best run):")
        keys = ["build", "eval", "hess", "convexify", "direct", "qp", "line_search", "kkt",
                "total"]
        print(f"{'problem':12s} {'N':>5s} " + " ".join(f"{k:>11s}" for k in keys)
              + f" {'qp_iters':>9s} {'direct':>7s} {'fallbk':>7s} {'facts':>7s} {'updates':>7s}")
        for r in prof_rows:
            p = r["profile"]
            print(f"{r['problem'][:12]:12s} {r['size']:5d} "
                  + " ".join(f"{p.get(k, 0.0):11.4f}" for k in keys)
                  + f" {p.get('qp_iters', 0):9d} {p.get('direct_steps', 0):7d}"
                  f" {p.get('direct_fallbacks', 0):7d} {p.get('direct_factorisations', 0):7d}"
                  f" {p.get('direct_updates', 0):7d}")
        print("(build: CasADi functions and patterns, in the first solve; direct: KKT solves "
              "of the equality QP, 'direct' steps taken, 'fallbk' handed to OSQP; facts / "
              "updates: KKT factorisations / active-set corrections solved through a Schur "
              "complement instead)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", nargs="+", default=list(PROBLEMS))
    ap.add_argument("--nodes", "--sizes", nargs="+", type=int, default=None)
    ap.add_argument("--backends", nargs="+", default=available_backends())
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--options", type=json.loads, default={},
                    help='backend options as JSON, e.g. \'{"sqp-osqp": {"max_iter": 100}}\'')
    args = ap.parse_args(argv)
    backends = sorted(args.backends, key=lambda b: b != "ipopt")  # ipopt first (reference)
    rows = run(args.problems, backends, repeat=args.repeat, sizes=args.nodes,
               options=args.options)
    print_table(rows)
    for pname in args.problems:
        for bname in backends:
            opts = {**PROBLEM_OPTIONS.get(pname, {}).get(bname, {}),
                    **args.options.get(bname, {})}
            if opts:
                print(f"options {pname} {bname}: {json.dumps(opts)}")
    return rows


if __name__ == "__main__":
    main()
