"""Command-line options that describe a participant (every command that builds a model)."""

from __future__ import annotations

import argparse

from ..anthropometry import SEGMENTS, SEXES, TABLE1, Participant, table1_participant
from ..errors import UsageError

_BODY_OPTIONS = ("height", "mass", "name", "sex", *(f"{s}_m" for s in SEGMENTS))


def add_participant_arguments(parser: argparse.ArgumentParser) -> None:
    """``--participant NAME`` (Table 1) or ``--height``/``--mass`` with optional overrides."""
    group = parser.add_argument_group("participant")
    group.add_argument("--participant", metavar="NAME",
                       help=f"a Table-1 participant ({', '.join(TABLE1)}); takes no other "
                            "participant option")
    group.add_argument("--height", type=float, metavar="M", help="body height (m, 0.5–2.5)")
    group.add_argument("--mass", type=float, metavar="KG", help="body mass (kg, 20–300)")
    group.add_argument("--name", help="participant name, data only (default 'participant')")
    group.add_argument("--sex", choices=SEXES, help="default unspecified")
    for segment in SEGMENTS:
        group.add_argument(f"--{segment}-m", type=float, metavar="M",
                           help=f"measured {segment} length (m), overrides the Winter fraction")


def given_participant_options(args: argparse.Namespace) -> list[str]:
    """The participant options given on the command line, as flags (``--height``, …)."""
    names = ("participant", *_BODY_OPTIONS)
    return [f"--{n.replace('_', '-')}" for n in names if getattr(args, n, None) is not None]


def participant_from_args(args: argparse.Namespace) -> Participant:
    """The participant the options describe; a :class:`UsageError` if they conflict."""
    if args.participant is not None:
        others = [f for f in given_participant_options(args) if f != "--participant"]
        if others:
            raise UsageError("--participant", f"cannot be combined with {', '.join(others)}",
                             "--participant NAME alone, or --height and --mass")
        return table1_participant(args.participant)
    if args.height is None or args.mass is None:
        missing = "--height" if args.height is None else "--mass"
        raise UsageError(missing, "is missing",
                         "--participant NAME (Table 1), or both --height and --mass")
    lengths = {s: getattr(args, f"{s}_m") for s in SEGMENTS if getattr(args, f"{s}_m") is not None}
    return Participant(height_m=args.height, mass_kg=args.mass,
                       name="participant" if args.name is None else args.name,
                       sex=args.sex or "unspecified", segment_lengths_m=lengths)
