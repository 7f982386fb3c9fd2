"""The ``pinid`` command line: one module per command, registered here.

Each command module has ``add_parser(subcommands)``; heavy imports (the bridge, meshcat,
matplotlib, dask) happen inside the command functions, so ``pinid --help`` stays fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ..errors import PinidError
from . import demo, identify, replay, slip, synth, urdf

COMMANDS = (urdf, synth, identify, replay, slip, demo)


def build_parser() -> argparse.ArgumentParser:
    """The ``pinid`` argument parser with every sub-command."""
    parser = argparse.ArgumentParser(
        prog="pinid", description="pinid: identify how people control their walking (URDF from "
        "anthropometry, synthetic trials, controller identification, replay, SLIP study).")
    subcommands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(subcommands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pinid`` console command; returns the exit code."""
    from backends import UnknownBackendError, get_backend

    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "backend", None) is not None:
            get_backend(args.backend)  # a misspelt name fails now, not after minutes of work
        return args.func(args)
    except (PinidError, UnknownBackendError) as error:
        print(f"pinid: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pinid: interrupted", file=sys.stderr)
        return 130
