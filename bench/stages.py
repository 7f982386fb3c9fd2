"""What each stage of an identification start costs, and which can be cut from a good start.

    PYTHONPATH=. python bench/stages.py --trials 1.80:75:1.2 --duration 6 \\
        --start informed --variants default no-stage1 loose pivtol warm

One :func:`pinid.identification.solve_start` per (trial, variant), from the same start gains
(``informed``: :mod:`pinid.identification.informed`; ``truth``; or ``wrong``: the slow tests' first
wrong start). Variants (combine them with ``+``, e.g. ``no-stage1+loose+pivtol``):

- ``default``: today's three stages (open-loop fit, fixed gains, free gains), IPOPT tol 1e-8;
- ``no-stage1``: without the fixed-gain stage 1 (``fixed_gain_stage=False``);
- ``loose``: the preparatory stages 0 and 1 at ``tol`` 1e-4 (acceptable_tol 1e-3);
- ``pivtol``: IPOPT ``mumps_pivtol`` 1e-8 in every stage;
- ``unperturbed``: the start's states are the low-passed data without the smooth random
  0.5° perturbation (``state_perturbation_deg=0``);
- ``raw-stage0``: stage 0 tracks the raw data, not the data low-passed at 6 Hz
  (``stage0_tracks_raw=True``);
- ``warm``: stage 2 warm-started from stage 1's multipliers (its x is stage 1's solution with
  the gains appended, so stage 1's bound multipliers are padded with zeros for the gains).

Printed: iterations and wall time per stage (solver build included; the solve's own time in
parentheses), the final RMS, and each gain's change from the ``default`` variant's answer in
units of its standard error. The trials are those of ``bench/basins.py`` (same cache).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid
sys.path.insert(0, str(Path(__file__).resolve().parent))

from basins import WRONG_FACTORS, make_case  # noqa: E402

from backends import Backend, get_backend  # noqa: E402
from pinid.gains import GAIN_NAMES, Gains  # noqa: E402
from pinid.identification import StartStrategy, solve_start  # noqa: E402

VARIANTS = ("default", "no-stage1", "loose", "pivtol", "warm", "unperturbed", "raw-stage0")
LOOSE = {"tol": 1e-4, "acceptable_tol": 1e-3}


class StagedBackend(Backend):
    """IPOPT with its own options per stage (call order), recording each solve; optionally
    warm-starting the last stage from the previous stage's multipliers."""

    def __init__(self, stage_options: list[dict], warm_last: bool = False):
        self.stage_options = stage_options
        self.warm_last = warm_last
        self.name = "ipopt"
        self.solves: list[dict] = []
        self._previous = None

    def solve(self, nlp, x0=None, lam_g0=None, lam_x0=None):
        index = min(len(self.solves), len(self.stage_options) - 1)
        options = dict(self.stage_options[index])
        options.setdefault("casadi_options", {"record_time": True})
        previous = self._previous
        if (self.warm_last and index == len(self.stage_options) - 1 and previous is not None
                and previous.lam_g.size == nlp.m and nlp.n >= previous.x.size):
            pad = np.zeros(nlp.n - previous.x.size)
            lam_g0, lam_x0 = previous.lam_g, np.concatenate([previous.lam_x, pad])
        result = get_backend("ipopt", **options).solve(nlp, x0, lam_g0, lam_x0)
        self.solves.append({"iterations": result.iterations,
                            "wall_time_s": result.wall_time_s,
                            "solve_s": float(result.stats.get("t_wall_total", np.nan)),
                            "status": result.status.value})
        self._previous = result
        return result


def variant_setup(variant: str):
    """(start strategy, per-stage IPOPT options, warm) of a ``+``-joined variant name."""
    parts = set(variant.split("+"))
    unknown = parts - set(VARIANTS)
    if unknown:
        raise SystemExit(f"unknown variant {', '.join(sorted(unknown))}; known: {VARIANTS}")
    settings = StartStrategy(
        fixed_gain_stage="no-stage1" not in parts,
        state_perturbation_deg=0.0 if "unperturbed" in parts else 0.5,
        stage0_tracks_raw="raw-stage0" in parts)
    common = {"mumps_pivtol": 1e-8} if "pivtol" in parts else {}
    preparatory = {**common, **(LOOSE if "loose" in parts else {})}
    stages = [preparatory, preparatory, common] if settings.fixed_gain_stage else [
        preparatory, common]
    return settings, stages, "warm" in parts


def start_of(case, start: str) -> Gains:
    truth = Gains.from_dict(case.trial.truth["gains"])
    if start == "truth":
        return truth
    if start == "wrong":
        return Gains.from_array(truth.to_array() * np.array(WRONG_FACTORS[0]))
    return case.informed.gains


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", nargs="+", default=["1.80:75:1.2"],
                        help="height_m:mass_kg:belt_speed_mps of each synthetic trial")
    parser.add_argument("--duration", type=float, default=6.0, help="trial duration (s)")
    parser.add_argument("--seed", type=int, default=1, help="synthetic trial seed")
    parser.add_argument("--start", choices=("informed", "truth", "wrong"), default="informed")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    args = parser.parse_args()
    from tqdm import tqdm

    cases = [make_case(spec, args.duration, args.seed) for spec in args.trials]
    rows = []
    jobs = [(c, v) for c in cases for v in args.variants]
    for case, variant in tqdm(jobs, desc="variants", unit="start"):
        settings, stages, warm = variant_setup(variant)
        backend = StagedBackend(stages, warm)
        result = solve_start(case.trial, case.model, case.path, 1,
                             initial_gains=start_of(case, args.start), strategy=settings,
                             backend=backend)
        rows.append((case, variant, result, backend.solves))
    truth_names = " ".join(f"{n:>7s}" for n in GAIN_NAMES)
    print(f"\nstart: {args.start}; gain change from 'default' in standard errors: {truth_names}")
    for case in cases:
        own = [r for r in rows if r[0] is case]
        reference = next((r[2] for r in own if r[1] == "default"), None)
        print(f"\n== {case.label}, {case.trial.duration_s:g} s, "
              f"truth RMS {case.truth_rms_deg:.3f}°")
        for _, variant, result, solves in own:
            stages = " + ".join(f"{s['iterations']} it {s['wall_time_s']:.0f} s "
                                f"({s['solve_s']:.0f})" for s in solves)
            change = ""
            if reference is not None and reference.gains and result.gains:
                change = " ".join(
                    f"{(result.gains[n] - reference.gains[n]) / se:+7.2f}"
                    if (se := reference.gain_standard_errors.get(n)) else "    n/a"
                    for n in GAIN_NAMES)
            print(f"{variant:26s} {result.status:>15s} RMS {result.rms_deg:.4f}° "
                  f"{result.iterations:5d} it {result.wall_time_s:6.0f} s | {stages} | {change}")


if __name__ == "__main__":
    main()
