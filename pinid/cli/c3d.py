"""``pinid import c3d FILE --markers MAP.toml`` and ``pinid export c3d TRIAL FILE``."""

from __future__ import annotations

import argparse


def add_import_format(formats) -> None:
    """Register ``c3d`` under ``pinid import``."""
    c3d = formats.add_parser(
        "c3d", help="a C3D file (markers, force plates, events) through a marker map",
        description="Read markers, force plates and events of a C3D file (with ezc3d) into a "
        "pinid trial: joint angles and pelvis position in the sagittal plane of the walking "
        "direction, belt speed 0 (overground), events from the file's EVENT group or else the "
        "plates and markers. The marker map format is documented in pinid/io/c3d.py; maps "
        "for common marker sets are in examples/maps/.")
    c3d.add_argument("file", metavar="FILE", help="the C3D file")
    c3d.add_argument("--markers", required=True, metavar="MAP.toml", dest="map_file",
                     help="the marker map")
    c3d.add_argument("--start", type=float, metavar="S",
                     help="window start in the file's time (s; default: the longest stretch "
                          "in which every mapped marker is seen)")
    c3d.add_argument("--duration", type=float, metavar="S", help="window length (s)")
    c3d.add_argument("--mass", type=float, metavar="KG",
                     help="body mass (default: the file's PROCESSING Bodymass)")
    c3d.add_argument("--height", type=float, metavar="M",
                     help="body height (default: the file's PROCESSING Height)")
    c3d.add_argument("--rate", type=float, default=50.0, metavar="HZ",
                     help="sample rate of the trial (default 50 Hz, the identification's)")
    c3d.add_argument("--max-gap", type=float, default=0.1, metavar="S",
                     help="longest marker gap to fill (default 0.1 s)")
    c3d.add_argument("--events-from", choices=("auto", "plates", "markers"), default="auto",
                     help="auto: the file's EVENT group if any, else plates and markers "
                          "(default); plates: ignore the EVENT group; markers: the heel and "
                          "toe markers alone (for a file with neither EVENT group nor plates)")
    c3d.add_argument("--name", help="trial name (default: the file's stem)")
    c3d.add_argument("-o", "--output", required=True, metavar="FILE", help="trial file")
    c3d.set_defaults(func=run_import)


def run_import(args: argparse.Namespace) -> int:
    from ..io.c3d import load_marker_map, read_c3d_trial
    from ..io.paths import check_output_file
    from ..trial import save_trial

    check_output_file(args.output, "output")
    imported = read_c3d_trial(args.file, load_marker_map(args.map_file), args.start,
                              args.duration, args.mass, args.height, args.rate, args.max_gap,
                              args.name, args.events_from)
    print(imported.summary())
    print(f"wrote {save_trial(imported.trial, args.output)}")
    return 0


def add_export_format(formats) -> None:
    """Register ``c3d`` under ``pinid export``."""
    c3d = formats.add_parser(
        "c3d", help="as a C3D file (markers, force plates, events, body mass and height)",
        description="Write a pinid trial as a C3D file: markers by the model's forward "
        "kinematics (examples/maps/pinid_export.toml maps them back), moved forward by the "
        "belt's travel; two force plates (one under each foot) from the model's contact "
        "forces; heel strikes and toe-offs in the EVENT group; mass and height in PROCESSING.")
    c3d.add_argument("trial", metavar="TRIAL", help="a pinid trial file")
    c3d.add_argument("output", metavar="FILE", help="the C3D file to write")
    c3d.add_argument("--no-plates", action="store_true", help="markers and events only")
    c3d.set_defaults(func=run_export)


def run_export(args: argparse.Namespace) -> int:
    from ..io.c3d_export import write_c3d_trial
    from ..io.paths import check_output_file
    from ..trial import load_trial

    check_output_file(args.output, "output")
    trial = load_trial(args.trial)
    written = write_c3d_trial(trial, args.output, plates=not args.no_plates)
    print(f"wrote {written} ({trial.duration_s:.1f} s of {trial.name}, "
          f"{trial.sample_rate_hz:.0f} Hz)")
    return 0
