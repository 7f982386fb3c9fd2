"""``pinid slip synth`` and ``pinid slip identify``: the SLIP step-to-step pipeline."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

MIN_BOOTSTRAP = 20
"""Fewest bootstrap resamples: the 95 % interval's ends are the 2.5th and 97.5th percentiles,
which need at least 20 resamples to differ from the extremes."""


def _cmd_synth(ns) -> int:
    from ..io.paths import check_output_file
    from ..slip.synth import SynthConfig, synthesize
    from .checks import check_seed, check_workers

    output = check_output_file(ns.output, "-o")  # before the subjects walk
    check_seed(ns.seed)
    check_workers(ns.workers)
    cfg = SynthConfig(subjects=ns.subjects, steps=ns.steps, seed=ns.seed)
    cfg.validate()
    t = time.perf_counter()
    data = synthesize(cfg, progress=not ns.quiet, workers=ns.workers)
    path = data.save(output)
    if not ns.quiet:
        print(f"wrote {path}: {data.n_subjects} subjects, {data.z_minus.shape[0]} step pairs "
              f"({int(data.test.sum())} held out) in {time.perf_counter() - t:.1f} s")
    return 0


def _cmd_identify(ns) -> int:
    from ..io.paths import check_output_folder
    from ..slip.pipeline import run_study
    from ..slip.report import write_report
    from ..slip.synth import SynthData
    from .checks import check_count, check_workers

    output = check_output_folder(ns.output, "-o")  # before the study runs
    check_count("--bootstrap", ns.bootstrap, MIN_BOOTSTRAP, 1_000_000)
    check_workers(ns.workers)
    data = SynthData.load(ns.data)
    t = time.perf_counter()
    study = run_study(data, workers=ns.workers, progress=not ns.quiet,
                      n_bootstrap=ns.bootstrap)
    paths = write_report(study, output)
    if not ns.quiet:
        print(_summary_text(study, time.perf_counter() - t, paths["report"]))
    return 0


def _summary_text(study, seconds, report_path) -> str:
    import numpy as np

    lines = [f"identified {len(study.results)} subjects in {seconds:.1f} s; report {report_path}"]
    for m in ("linear", "optimized", "sindy"):
        errs = [k[m] for k in study.k_errors if k[m] is not None]
        ill = sum(1 for r in study.results if r.status.get(m, "ok") != "ok")
        falls = sum(v for v in study.stats["falls"][m] if v is not None)
        if errs:
            lines.append(f"  {m:9s}: K rel. error max {max(errs):.4f}, median "
                         f"{float(np.median(errs)):.4f}; falls {falls}; ill-posed {ill}")
        else:
            lines.append(f"  {m:9s}: no K (ill-posed {ill})")
    return "\n".join(lines)


def add_parser(subcommands) -> argparse.ArgumentParser:
    """Register ``slip`` (with ``synth`` and ``identify``) on ``subparsers``."""
    p = subcommands.add_parser("slip", help="SLIP step-to-step controller identification",
                              description="SLIP step-to-step identification (linear, optimised, "
                              "SINDY) on synthetic walkers with a known controller.")
    sub = p.add_subparsers(dest="slip_command", metavar="{synth,identify}")
    sub.required = True
    s = sub.add_parser("synth", help="synthesise subjects with a known step-to-step controller")
    s.add_argument("--subjects", type=int, default=12)
    s.add_argument("--steps", type=int, default=600)
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("-o", "--output", default="slip.npz")
    s.add_argument("--workers", type=int, default=None, help="processes (default: all CPUs)")
    s.add_argument("-q", "--quiet", action="store_true")
    s.set_defaults(func=_cmd_synth)
    i = sub.add_parser("identify", help="identify J, K with three methods and evaluate them")
    i.add_argument("data", type=Path, help=".npz written by `slip synth`")
    i.add_argument("-o", "--output", default="slip_report")
    i.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples")
    i.add_argument("--workers", type=int, default=None, help="processes (default: all CPUs)")
    i.add_argument("-q", "--quiet", action="store_true")
    i.set_defaults(func=_cmd_identify)
    return p
