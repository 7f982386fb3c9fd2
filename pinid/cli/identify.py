"""``pinid identify``: the controller gains of a trial, from several starts."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def run(args: argparse.Namespace) -> int:
    from ..identification import IdentificationSettings, format_identification, identify
    from ..io.paths import check_output_file
    from ..trial import load_trial
    from .checks import check_count, check_seed, check_workers

    output = check_output_file(args.output, "-o", inputs=[args.trial])
    check_count("--starts", args.starts, 1, 10000)
    check_seed(args.seed)
    check_workers(args.workers)
    check_count("--torque-knots", args.torque_knots, 1, 1000)
    trial = load_trial(args.trial)
    settings = IdentificationSettings(
        torque_knot_interval=args.torque_knots,
        contact_margin_bw=None if args.no_contact_constraints else 0.0)
    result = identify(trial, backend=args.backend, starts=args.starts, seed=args.seed,
                      workers=args.workers, swing_path=args.swing_path, progress=True,
                      settings=settings)
    result.trial_file = str(Path(args.trial).resolve())
    result.save(output)
    print(format_identification(result))
    print(f"wrote {output}")
    if result.best is None:
        print(f"pinid: no start converged; {output} holds every start's status", file=sys.stderr)
        return 1
    return 0


def add_parser(subcommands) -> argparse.ArgumentParser:
    parser = subcommands.add_parser("identify", help="identify controller gains from a trial")
    parser.add_argument("trial", metavar="TRIAL", help="a pinid trial file")
    parser.add_argument("--backend", default="ipopt", help="NLP backend (ipopt, sqp-osqp, …)")
    parser.add_argument("--starts", type=int, default=10, help="random starts (default 10)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the first start")
    parser.add_argument("--workers", type=int, default=1, help="parallel processes")
    parser.add_argument("--swing-path", default="auto", choices=("auto", "stored", "fit"),
                        help="swing-path shape: stored with the trial, fitted to its swings, or "
                             "auto (stored if present)")
    parser.add_argument("--torque-knots", type=int, default=5, metavar="NODES",
                        help="open-loop torques piecewise linear with knots every NODES nodes "
                             "(default 5 = 0.1 s at 50 Hz; 1 = one per node, as the paper)")
    parser.add_argument("--no-contact-constraints", action="store_true",
                        help="let the model touch down where it likes (the paper's problem); "
                             "by default its contact phases follow the trial's gait events")
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="result JSON")
    parser.set_defaults(func=run)
    return parser
