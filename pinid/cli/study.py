"""``pinid study init|run|report``: the gait paper's study from the command line."""

from __future__ import annotations

import argparse
from pathlib import Path


def _cmd_init(args: argparse.Namespace) -> int:
    from ..study.cohort import TABLE1_SPEEDS_MPS, table1_study
    from ..study.writing import write_study

    study = table1_study(participants=args.participants,
                         speeds_mps=args.speeds or TABLE1_SPEEDS_MPS, duration_s=args.duration,
                         periods=not args.no_periods, starts=args.starts, seed=args.seed)
    path = write_study(study, args.output)
    print(f"wrote {path}: {len(study.trials)} trials × {len(study.periods)} periods × "
          f"{study.starts} starts = {study.start_count} starts")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from ..study.runner import run_study
    from ..study.spec import load_study

    study = load_study(args.study)
    summary = run_study(study, args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.quiet,
                        say=lambda notice: print(f"pinid study run: {notice}", flush=True))
    print(summary.line())
    for failure in summary.failures:
        print(f"  failed: {failure['trial_id']} period {failure['period_index'] + 1} start "
              f"{failure['start_index'] + 1}: {failure['error_type']}: {failure['error']}")
    if summary.failed:
        print(f"{summary.failed} starts failed (recorded in {Path(args.out) / 'failures'}); "
              "a rerun retries them")
        return 1
    print(f"results in {args.out}; next: pinid study report {args.out} -o REPORT/")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from ..study.report import write_report

    index = write_report(args.results, args.output, figure_trial=args.trial)
    print(f"wrote {index}")
    return 0


def add_parser(commands) -> None:
    """Add ``pinid study`` and its sub-commands to the ``pinid`` sub-parsers."""
    study = commands.add_parser("study", help="the gait paper's study: cohort × speeds × "
                                "periods × starts on Dask, resumable, tables and figures")
    actions = study.add_subparsers(dest="study_command", required=True, metavar="ACTION")

    init = actions.add_parser("init", help="write a study file of the synthetic Table-1 cohort")
    init.add_argument("--cohort", default="table1", choices=("table1",),
                      help="the cohort (Table 1's nine participants)")
    init.add_argument("--participants", nargs="+", metavar="NAME",
                      help="only these Table-1 participants (default all nine)")
    init.add_argument("--speeds", nargs="+", type=float, metavar="MPS",
                      help="mean belt speeds (m/s, default 0.8 1.2 1.6)")
    init.add_argument("--duration", type=float, default=10.0, metavar="S",
                      help="identified data per trial, period 1 (s, default 10)")
    init.add_argument("--no-periods", action="store_true",
                      help="no S5 cross-check (by default periods 2 and 3 are added and the "
                           "synthetic trials are three times as long)")
    init.add_argument("--starts", type=int, default=10, help="random starts (default 10)")
    init.add_argument("--seed", type=int, default=1,
                      help="seed of the true gains and of the starts (default 1)")
    init.add_argument("-o", "--output", required=True, metavar="FILE", help="study file")
    init.set_defaults(func=_cmd_init)

    run = actions.add_parser("run", help="run a study on Dask (resumes where it stopped)")
    run.add_argument("study", metavar="STUDY", help="study file (TOML)")
    run.add_argument("--out", required=True, metavar="DIR", help="results folder")
    run.add_argument("--workers", type=int, metavar="N",
                     help="local worker processes, one thread each (default: one per core; "
                          "fewer if their predicted peak memory does not fit)")
    run.add_argument("--scheduler", metavar="tcp://HOST:8786",
                     help="use the running Dask cluster at this scheduler address")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)

    report = actions.add_parser("report", help="tables (CSV, Markdown) and figures (PNG)")
    report.add_argument("results", metavar="DIR", help="results folder of pinid study run")
    report.add_argument("-o", "--output", required=True, metavar="REPORT",
                        help="report folder (index.md links every file)")
    report.add_argument("--trial", metavar="ID",
                        help="trial of Figs 2 and 4, e.g. M5_1.2 (default: the converged "
                             "trial of median R²)")
    report.set_defaults(func=_cmd_report)
