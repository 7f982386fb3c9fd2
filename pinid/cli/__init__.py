"""The ``pinid`` command line: one module per command, registered here.

Each command module has ``add_parser(subcommands)``; heavy imports (the bridge, meshcat,
matplotlib, dask) happen inside the command functions, so ``pinid --help`` stays fast.

Exit codes: 0 done, 1 the work ran but failed (no start converged, a write failed), 2 bad
input (one line on stderr naming the option, field or file; nothing written), 130 interrupted.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence

from ..errors import PinidError, UsageError
from . import demo, identify, moore, replay, slip, study, synth, urdf

COMMANDS = (urdf, synth, identify, replay, moore, study, slip, demo)

class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and whose values may be negative numbers.

    argparse prints its whole usage block before the message and reads ``-1e7`` or ``-inf``
    as an option (only ``-1`` and ``-1.5`` count as numbers). Here a parse error raises
    :class:`~pinid.errors.UsageError`, which :func:`main` prints in one line, and every token
    that Python reads as a float is a value, so ``--height -1e7`` reaches the range check.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(
            r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)

    def error(self, message: str):
        raise UsageError(self.prog, message)


def build_parser() -> argparse.ArgumentParser:
    """The ``pinid`` argument parser with every sub-command."""
    parser = Parser(
        prog="pinid", description="pinid: identify how people control their walking (URDF from "
        "anthropometry, synthetic trials, controller identification, replay, measured data, "
        "studies, SLIP step-to-step identification).")
    subcommands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(subcommands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pinid`` console command; returns the exit code."""
    from backends import UnknownBackendError, get_backend

    try:
        args = build_parser().parse_args(argv)
        if getattr(args, "backend", None) is not None:
            get_backend(args.backend)  # a misspelt name fails now, not after minutes of work
        return args.func(args)
    except (PinidError, UnknownBackendError) as error:
        print(f"pinid: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # the disk filled or a folder vanished while writing
        where = f"{error.filename}: " if error.filename else ""
        print(f"pinid: error: {where}{error.strerror or error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("pinid: interrupted", file=sys.stderr)
        return 130
