"""How long ``import pinid`` takes in a fresh interpreter (target: under 0.5 s).

    PYTHONPATH=. python bench/import_time.py [--repeat 7]

Runs ``python -X importtime -c "import pinid"`` ``--repeat`` times and prints the median
cumulative import time of ``pinid`` (numpy included, the interpreter's own start-up not) and
the wall time of the whole process beside that of ``python -c pass``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

TARGET_S = 0.5


def _pinid_import_s() -> tuple[float, float]:
    """(cumulative import time of pinid, wall time of the process), seconds."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-X", "importtime", "-c", "import pinid"],
                          capture_output=True, text=True, check=True)
    wall = time.perf_counter() - start
    for line in done.stderr.splitlines():
        fields = [f.strip() for f in line.removeprefix("import time:").split("|")]
        if len(fields) == 3 and fields[2] == "pinid":
            return int(fields[1]) * 1e-6, wall
    raise RuntimeError("no import-time line for pinid")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    runs = [_pinid_import_s() for _ in range(args.repeat)]
    bare = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        bare.append(time.perf_counter() - start)
    imported = statistics.median(r[0] for r in runs)
    wall = statistics.median(r[1] for r in runs)
    print(f"import pinid: {imported:.3f} s (median of {args.repeat}; target < {TARGET_S} s)")
    print(f"process wall time: {wall:.3f} s, bare interpreter {statistics.median(bare):.3f} s")
    return 0 if imported < TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
