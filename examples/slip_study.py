"""Compare step-to-step identification methods on synthetic SLIP walkers (the second paper).

    python examples/slip_study.py [--out slip-study]

Synthesises perturbed SLIP walking for a small group of subjects, fits the linear, optimised
and SINDY step-to-step controllers, evaluates them on held-out steps and writes a report.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pinid.slip import run_demo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("slip-study"), help="output folder")
    args = parser.parse_args()
    for key, value in run_demo(args.out).items():
        print(f"{key}: {value}")


if __name__ == "__main__":
    main()
