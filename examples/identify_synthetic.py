"""Identify the foot-placement controller of a synthetic participant, end to end.

    python examples/identify_synthetic.py [--height 1.80] [--mass 75] [--duration 10]
                                          [--starts 3] [--workers 2] [--out result.json]

A URDF from height and mass (Winter anthropometry), a periodic gait at 1.2 m/s, a perturbed
trial made by the closed loop with known gains (0.5° joint-angle noise), then multi-start
identification with IPOPT; prints the recovered gains beside the truth. About 3 minutes per
start for a 10-s trial on one core.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pinid
from pinid.identification import format_identification, identify
from pinid.model import GaitModel
from pinid.synthetic import make_synthetic_trial


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--height", type=float, default=1.80, help="body height (m)")
    parser.add_argument("--mass", type=float, default=75.0, help="body mass (kg)")
    parser.add_argument("--duration", type=float, default=10.0, help="trial length (s)")
    parser.add_argument("--starts", type=int, default=3, help="identification starts")
    parser.add_argument("--workers", type=int, default=1, help="parallel local processes")
    parser.add_argument("--out", type=Path, default=Path("result.json"), help="result file")
    args = parser.parse_args()

    participant = pinid.Participant(height_m=args.height, mass_kg=args.mass, name="example")
    model = GaitModel.from_participant(participant)
    made = make_synthetic_trial(model, participant, belt_speed_mps=1.2,
                                duration_s=args.duration, progress=True)
    result = identify(made.trial, backend="ipopt", starts=args.starts, seed=1,
                      workers=args.workers, model=model, progress=True)
    print(format_identification(result))
    print(f"result: {result.save(args.out)}")


if __name__ == "__main__":
    main()
