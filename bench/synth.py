"""Synthesis cost: the closed-loop solve of ``pinid synth`` on the expanded SX graph (pinid's
default) against the MX graph, measured in one run from the same periodic gait.

    python bench/synth.py [--duration 4] [--height 1.80 --mass 75 --speed 1.2]

Printed per graph: the closed loop's wall time (solver build included), IPOPT iterations and
time per iteration, then the ratio MX / SX. The periodic gait is solved once and shared, so
only the closed loop is compared.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pinid import Participant  # noqa: E402
from pinid.model import GaitModel  # noqa: E402
from pinid.periodic import periodic_gait  # noqa: E402
from pinid.synthetic import closed_loop_backend, make_synthetic_trial  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="trial length (s)")
    parser.add_argument("--height", type=float, default=1.80, help="body height (m)")
    parser.add_argument("--mass", type=float, default=75.0, help="body mass (kg)")
    parser.add_argument("--speed", type=float, default=1.2, help="mean belt speed (m/s)")
    args = parser.parse_args()
    participant = Participant(args.height, args.mass, "bench")
    model = GaitModel.from_participant(participant)
    start = time.perf_counter()
    gait = periodic_gait(model, args.speed)
    print(f"periodic gait: {time.perf_counter() - start:.1f} s")
    times = {}
    for graph, expand in (("SX", None), ("MX", False)):
        backend = closed_loop_backend("ipopt", expand=expand)
        start = time.perf_counter()
        made = make_synthetic_trial(model, participant, args.speed, args.duration,
                                    periodic=gait, backend=backend)
        times[graph] = time.perf_counter() - start
        print(f"{graph}: closed loop {times[graph]:.1f} s, {made.iterations} iterations, "
              f"{1e3 * times[graph] / max(made.iterations, 1):.0f} ms per iteration "
              f"({made.solve_status})")
    print(f"MX / SX: {times['MX'] / times['SX']:.2f}x")


if __name__ == "__main__":
    main()
