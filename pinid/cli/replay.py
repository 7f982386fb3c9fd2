"""``pinid replay``: a trial or identification result in the browser (meshcat)."""

from __future__ import annotations

import argparse


def run(args: argparse.Namespace) -> int:
    from ..errors import UsageError, check_number
    from ..io.atomic import write_text_atomic
    from ..io.paths import check_input_file, check_output_file
    from ..replay import replay_html_text, serve

    path = check_input_file(args.source, "RESULT_OR_TRIAL")
    check_number("--speed", args.speed, 0.01, 100.0, "× real time", UsageError)
    html = args.html
    if html is None and not args.serve:
        html = path.with_suffix(".replay.html")
    if html is not None:
        html = check_output_file(html, "--html", inputs=[path])
        html_text, info = replay_html_text(path, speed=args.speed)
        out = write_text_atomic(html, html_text)
        arrows = f"GRF arrows from {info.grf}" if info.grf else "no GRF stored: arrows omitted"
        print(f"{out} ({out.stat().st_size / 1e6:.2f} MB, {info.duration_s:.2f} s, "
              f"{info.frames} frames, {arrows})")
    if args.serve:
        serve(path, speed=args.speed)
    return 0


def add_parser(subcommands) -> argparse.ArgumentParser:
    """Register ``replay RESULT_OR_TRIAL [--html out.html] [--serve] [--speed 1.0]``."""
    parser = subcommands.add_parser(
        "replay", help="replay a trial or identification result in the browser (meshcat)",
        description="Replay a trial (measured motion) or an identification result (identified "
                    "motion, measured motion as a translucent ghost). Without --html or "
                    "--serve, writes RESULT_OR_TRIAL with the suffix .replay.html.")
    parser.add_argument("source", metavar="RESULT_OR_TRIAL",
                        help="a pinid trial or identification-result JSON file")
    parser.add_argument("--html", metavar="OUT.html",
                        help="write one self-contained HTML file (plays offline)")
    parser.add_argument("--serve", action="store_true",
                        help="start the live viewer on 127.0.0.1 and print its URL; Ctrl-C stops")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="playback speed, 1 = real time (default 1.0)")
    parser.set_defaults(func=run)
    return parser
