"""A small SLIP step-to-step study (3 subjects × 120 steps), for the demo and examples."""

from __future__ import annotations

import time
from pathlib import Path


def run_demo(out_dir: Path) -> dict:
    """A small study (3 subjects × 120 steps): synthesise, identify, report into ``out_dir``."""
    from .pipeline import run_study
    from .report import write_report
    from .synth import SynthConfig, synthesize

    out_dir = Path(out_dir)
    t = time.perf_counter()
    data = synthesize(SynthConfig(subjects=3, steps=120, seed=7))
    data.save(out_dir / "slip_demo.npz")
    study = run_study(data, n_bootstrap=200)
    paths = write_report(study, out_dir / "slip_report")
    return {
        "subjects": data.n_subjects,
        "steps": int(data.z_minus.shape[0]),
        "K_rel_error": {m: [k[m] for k in study.k_errors] for m in ("linear", "optimized",
                                                                   "sindy")},
        "falls": study.stats["falls"],
        "report": str(paths["report"]),
        "seconds": round(time.perf_counter() - t, 2),
    }
