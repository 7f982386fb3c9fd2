"""``pinid import moore FOLDER`` and ``pinid export moore TRIAL DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_import_parser(subparsers) -> None:
    """``pinid import moore`` and ``pinid import table``: measured data → a pinid trial file."""
    from . import c3d, table

    command = subparsers.add_parser("import", help="convert measured data into a pinid trial")
    formats = command.add_subparsers(dest="format", required=True, metavar="FORMAT")
    table.add_import_format(formats)
    c3d.add_import_format(formats)
    moore = formats.add_parser(
        "moore", help="a trial folder of the Moore, Hnat & van den Bogert 2015 data set",
        description="Read T020/ (mocap-020.txt, record-020.txt, meta-020.yml) into a pinid "
        "trial: joint angles and pelvis position from the markers, belt speed from the "
        "record file, gait events from the force plates.")
    moore.add_argument("folder", metavar="FOLDER", help="trial folder, e.g. T020/")
    moore.add_argument("--event", default="Longitudinal Perturbation",
                       help="event letter or name (default 'Longitudinal Perturbation')")
    moore.add_argument("--start", type=float, default=0.0, metavar="S",
                       help="window start, seconds after the event starts (default 0)")
    moore.add_argument("--duration", type=float, metavar="S",
                       help="window length (s; default: to the event's end)")
    moore.add_argument("--rate", type=float, default=50.0, metavar="HZ",
                       help="sample rate of the trial (default 50 Hz, the identification's)")
    moore.add_argument("--max-gap", type=float, default=0.1, metavar="S",
                       help="longest marker gap to fill (default 0.1 s)")
    moore.add_argument("--marker-lowpass", type=float, metavar="HZ",
                       help="low-pass the markers first (default: no filter)")
    moore.add_argument("--event-threshold", type=float, metavar="N",
                       help="vertical force of a foot on the ground (default 0.05 body "
                            "weights, as pinid's synthetic trials; the data set's reference "
                            "practice is 27 N with --event-lowpass 10)")
    moore.add_argument("--event-lowpass", type=float, default=0.0, metavar="HZ",
                       help="low-pass of the plate forces for events (default 0: none)")
    moore.add_argument("-o", "--output", required=True, metavar="FILE", help="trial file")
    moore.set_defaults(func=run_import)


def run_import(args: argparse.Namespace) -> int:
    from ..io.moore import read_moore_trial
    from ..trial import save_trial

    imported = read_moore_trial(args.folder, args.event, args.start, args.duration, args.rate,
                                args.max_gap, args.marker_lowpass, args.event_threshold,
                                args.event_lowpass or None)
    print(imported.summary())
    print(f"wrote {save_trial(imported.trial, args.output)}")
    return 0


def add_export_parser(subparsers) -> None:
    """``pinid export moore``: any pinid trial → a Moore (2015) trial folder."""
    from . import c3d

    command = subparsers.add_parser("export", help="write a pinid trial in another format")
    formats = command.add_subparsers(dest="format", required=True, metavar="FORMAT")
    c3d.add_export_format(formats)
    moore = formats.add_parser(
        "moore", help="as a trial folder of the Moore 2015 data set",
        description="Write DIR/T020/ (mocap, record, meta) from a pinid trial: markers by the "
        "model's forward kinematics plus noise, force plates from its contact forces.")
    moore.add_argument("trial", metavar="TRIAL", help="a pinid trial file")
    moore.add_argument("out_dir", metavar="DIR", help="folder to write T<id>/ into")
    moore.add_argument("--trial-id", type=int, default=20, help="trial number (default 20)")
    moore.add_argument("--marker-set", default="full", choices=("full", "lower"))
    moore.add_argument("--dflow-version", default="3.16.2",
                       help="D-Flow version in the meta file; up to 3.16.1 lost markers "
                            "repeat their last value, later they are zeros (default 3.16.2)")
    moore.add_argument("--marker-noise-mm", type=float, default=0.5,
                       help="marker noise standard deviation (mm, default 0.5)")
    moore.add_argument("--seed", type=int, default=0, help="seed of the noise and the rates")
    moore.set_defaults(func=run_export)


def run_export(args: argparse.Namespace) -> int:
    from ..io.moore_export import export_moore_trial
    from ..trial import load_trial

    trial = load_trial(args.trial)
    written = export_moore_trial(trial, Path(args.out_dir), args.trial_id, args.marker_set,
                                 args.dflow_version, args.marker_noise_mm / 1000.0, args.seed)
    print(f"wrote {written.mocap}, {written.record.name}, {written.meta.name} "
          f"({trial.duration_s:.1f} s of {trial.name})")
    return 0


def add_parser(subcommands) -> None:
    """Register ``import moore`` and ``export moore``."""
    add_import_parser(subcommands)
    add_export_parser(subcommands)
