"""Time the full SLIP study: 12 subjects × 600 steps, three methods, evaluation, report.

    PYTHONPATH=. python bench/slip.py [--subjects 12] [--steps 600] [--out /tmp/slip_bench]

Prints wall-clock and CPU time (this process + worker processes) of synthesis and of the
identification + evaluation + report separately.
"""

import argparse
import resource
import time
from pathlib import Path

import numpy as np

from pinid.slip.pipeline import run_study
from pinid.slip.report import write_report
from pinid.slip.synth import SynthConfig, synthesize


def cpu():
    s = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--subjects", type=int, default=12)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("/tmp/slip_bench"))
    a = ap.parse_args()
    t0, c0 = time.perf_counter(), cpu()
    data = synthesize(SynthConfig(subjects=a.subjects, steps=a.steps, seed=a.seed))
    data.save(a.out / "slip.npz")
    t1, c1 = time.perf_counter(), cpu()
    study = run_study(data)
    write_report(study, a.out / "slip_report")
    t2, c2 = time.perf_counter(), cpu()
    print(f"synth     {a.subjects} x {a.steps}: wall {t1 - t0:6.1f} s, cpu {c1 - c0:6.1f} s")
    print(f"identify  3 methods + evaluation + report: wall {t2 - t1:6.1f} s, "
          f"cpu {c2 - c1:6.1f} s  {study.timings}")
    for m in ("linear", "optimized", "sindy"):
        e = np.array([k[m] for k in study.k_errors if k[m] is not None])
        print(f"K rel. error {m:9s}: max {e.max():.4f} median {np.median(e):.4f} "
              f"per subject {np.round(e, 4).tolist()}")
    print("falls", study.stats["falls"])


if __name__ == "__main__":
    main()
