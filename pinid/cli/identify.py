"""``pinid identify``: the controller gains of a trial, from several starts."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..settings import default, field_help

STARTS_FROM = ("informed", "random", "truth")
"""``pinid.identification.STARTS_FROM``, spelled out so that ``pinid --help`` does not import
the identification (a test checks they agree)."""


def run(args: argparse.Namespace) -> int:
    from ..identification import format_identification, identify
    from ..io.paths import check_output_file
    from ..trial import load_trial
    from .checks import check_count, check_seed, check_workers

    output = check_output_file(args.output, "-o", inputs=[args.trial])
    check_count("--starts", args.starts, 1, 10000)
    check_seed(args.seed)
    check_workers(args.workers)
    check_count("--torque-knots", args.torque_knots, 1, 1000)
    trial = load_trial(args.trial)
    result = identify(trial, backend=backend_from_args(args), starts=args.starts, seed=args.seed,
                      workers=args.workers, swing_path=args.swing_path, progress=True,
                      formulation=formulation_from_args(args), starts_from=args.starts_from)
    result.trial_file = str(Path(args.trial).resolve())
    result.save(output)
    print(format_identification(result))
    print(f"wrote {output}")
    if result.best is None:
        print(f"pinid: no start converged; {output} holds every start's status", file=sys.stderr)
        return 1
    return 0


def backend_from_args(args: argparse.Namespace):
    """The identification backend that ``--backend`` and ``--full-solve`` choose."""
    from ..identification import identification_backend

    return identification_backend(args.backend, acceptable_stop=False if args.full_solve
                                  else None)


def formulation_from_args(args: argparse.Namespace):
    """The :class:`~pinid.identification.Formulation` that the command-line flags choose."""
    from ..gains import PAPER_GAIN_BOUNDS, WIDE_GAIN_BOUNDS
    from ..identification import Formulation

    contact = {"contact_margin_bw": None} if args.no_contact_constraints else {}
    bounds = WIDE_GAIN_BOUNDS if args.gain_bounds == "wide" else PAPER_GAIN_BOUNDS
    released = {"released_gain_bounds": dict(WIDE_GAIN_BOUNDS) if args.release else None}
    return Formulation(torque_knot_interval=args.torque_knots,
                       torque_knots_at_phase_changes=args.phase_knots,
                       contact_rows=args.contact_rows, gain_bounds=dict(bounds),
                       **contact, **released)


def add_parser(subcommands) -> argparse.ArgumentParser:
    from ..identification.formulation import CONTACT_ROWS, FIRST_SEED, Formulation

    parser = subcommands.add_parser("identify", help="identify controller gains from a trial")
    parser.add_argument("trial", metavar="TRIAL", help="a pinid trial file")
    parser.add_argument("--backend", default="ipopt", help="NLP backend (ipopt, sqp-osqp)")
    parser.add_argument("--starts", type=int, default=10, help="starts (default 10)")
    parser.add_argument("--starts-from", default="informed", choices=STARTS_FROM,
                        help="start gains: the data-driven estimate and copies perturbed "
                             "around it (informed, default), uniform within the bounds as the "
                             "paper (random), or a synthetic trial's truth (truth)")
    parser.add_argument("--seed", type=int, default=FIRST_SEED,
                        help=f"seed of the first start (default {FIRST_SEED})")
    parser.add_argument("--workers", type=int, default=1, help="parallel processes")
    parser.add_argument("--swing-path", default="auto", choices=("auto", "stored", "fit"),
                        help="swing-path shape: stored with the trial, fitted to its swings, or "
                             "auto (stored if present)")
    parser.add_argument("--torque-knots", type=int, metavar="NODES",
                        default=default(Formulation, "torque_knot_interval"),
                        help=field_help(Formulation, "torque_knot_interval"))
    parser.add_argument("--phase-knots", action=argparse.BooleanOptionalAction,
                        default=default(Formulation, "torque_knots_at_phase_changes"),
                        help=field_help(Formulation, "torque_knots_at_phase_changes"))
    parser.add_argument("--no-contact-constraints", action="store_true",
                        help="drop the contact-phase constraints (the paper's problem); "
                             "without this flag: " + field_help(Formulation, "contact_margin_bw"))
    parser.add_argument("--contact-rows", choices=CONTACT_ROWS,
                        default=default(Formulation, "contact_rows"),
                        help=field_help(Formulation, "contact_rows"))
    parser.add_argument("--gain-bounds", choices=("paper", "wide"), default="paper",
                        help="PD gain bounds: the gait paper's (Kp 500-5000 N m/rad, Kd "
                             "100-1000 N m s/rad; default) or wide (from 1: measured walking, "
                             "whose swing knees are nearly passive)")
    parser.add_argument("--release", action=argparse.BooleanOptionalAction,
                        default=default(Formulation, "released_gain_bounds") is not None,
                        help="release the gains held on a --gain-bounds bound to the wide "
                             "bounds: " + field_help(Formulation, "released_gain_bounds"))
    parser.add_argument("--full-solve", action="store_true",
                        help="IPOPT: solve every stage to tol in one solve, without the stop "
                             "at the acceptable level and the polish from there (slower)")
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="result JSON")
    parser.set_defaults(func=run)
    return parser
