"""Synthesis cost: the closed-loop solve of ``pinid synth`` as pinid makes it (the dynamics'
derivatives node by node, :mod:`backends.separable`; torque knots every 0.1 s and at the phase
changes) against the same with the derivatives of the flattened SX graph (``flat``), against
pinid 0.1's configuration (flat derivatives, no knots at the phase changes: ``v0.1``), against
pinid before its speed work (also on the MX graph: ``filed``), without the phase knots
only, and on the MX graph, measured in one run from the same periodic gait. ``filed`` and
``v0.1`` keep the allocator's defaults (:mod:`backends.process`), so they
come first.

    python bench/synth.py [--duration 4] [--height 1.80 --mass 75 --speed 1.2]
        [--configs filed v0.1 cold default flat no-phase-knots mx]

Printed per configuration: the closed loop's wall time (solver build included), IPOPT iterations,
time per iteration and status, its split into building the solver (expanding the graph, generating
the derivatives), evaluating the functions, IPOPT's own work (mostly the linear solver) and pinid's
(posing the problem, detecting events, adding noise), then each one's time over the default's. The
periodic gait is solved once and shared, so only the closed loop is compared; each
configuration builds its own solver (``cold`` also compiles its node derivatives anew, the
others after it load them from the disk cache).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid

from backends import get_backend, shared_solvers  # noqa: E402
from pinid import Participant  # noqa: E402
from pinid.benchmark import TimedBackend  # noqa: E402
from pinid.model import GaitModel  # noqa: E402
from pinid.periodic import periodic_gait  # noqa: E402
from pinid.synthetic import closed_loop_backend, make_synthetic_trial  # noqa: E402

_PROCESS_DEFAULTS = {"reuse_freed_memory": False}
"""The allocator's defaults (:mod:`backends.process`; process-wide)."""
CONFIGS = {
    "filed": ("pinid before its speed work: the MX graph, MUMPS's automatic ordering, no knots "
              "at the phase changes", {"separable": False, "expand": False,
                                       "mumps_pivot_order": 7, **_PROCESS_DEFAULTS}, False),
    "v0.1": ("pinid 0.1: derivatives of the flat SX graph, MUMPS's automatic ordering, no "
             "knots at the phase changes", {"separable": False, "mumps_pivot_order": 7,
                                            **_PROCESS_DEFAULTS}, False),
    "default": ("node derivatives, knots at the phase changes (default)",
                {}, True),
    "flat": ("derivatives of the flat SX graph, knots at the phase changes",
             {"separable": False}, True),
    "no-phase-knots": ("node derivatives, no knots at the phase changes", {}, False),
    "mx": ("MX graph throughout, knots at the phase changes",
           {"separable": False, "expand": False}, True),
    "cold": ("as the default, the node derivatives compiled anew (an empty disk cache)",
             {"cold": True}, True),
}
"""name: (label, ``closed_loop_backend``'s options, ``torque_knots_at_phase_changes``)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="trial length (s)")
    parser.add_argument("--height", type=float, default=1.80, help="body height (m)")
    parser.add_argument("--mass", type=float, default=75.0, help="body mass (kg)")
    parser.add_argument("--speed", type=float, default=1.2, help="mean belt speed (m/s)")
    parser.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS),
                        help="configurations to compare (the first is the reference)")
    args = parser.parse_args()
    plain = [_PROCESS_DEFAULTS.items() <= CONFIGS[name][1].items() for name in args.configs]
    if plain != sorted(plain, reverse=True):
        parser.error("filed and v0.1 must come before the other configurations (the default's "
                     "allocator setting is process-wide and would carry over)")
    participant = Participant(args.height, args.mass, "bench")
    model = GaitModel.from_participant(participant)
    start = time.perf_counter()
    # Solved with the process's own defaults when a configuration needs them.
    gait = periodic_gait(model, args.speed,
                         backend=get_backend("ipopt", **(_PROCESS_DEFAULTS if any(plain) else {})))
    print(f"periodic gait: {time.perf_counter() - start:.1f} s")
    times = {}
    for name in args.configs:
        label, options, phase_knots = CONFIGS[name]
        solves: list[dict] = []
        options = dict(options)
        shared_solvers.clear()  # each configuration builds its own solver
        saved = os.environ.get("BACKENDS_CACHE_DIR")
        if options.pop("cold", False):
            os.environ["BACKENDS_CACHE_DIR"] = tempfile.mkdtemp(prefix="pinid-bench-cold-")
        backend = TimedBackend(closed_loop_backend("ipopt", **options), solves)
        start = time.perf_counter()
        made = make_synthetic_trial(model, participant, args.speed, args.duration,
                                    periodic=gait, backend=backend,
                                    torque_knots_at_phase_changes=phase_knots)
        times[name] = time.perf_counter() - start
        if saved is None:
            os.environ.pop("BACKENDS_CACHE_DIR", None)
        else:
            os.environ["BACKENDS_CACHE_DIR"] = saved
        split = {part: sum(solve[part] for solve in solves)
                 for part in ("build", "evaluations", "ipopt")}
        print(f"{label}: closed loop {times[name]:.1f} s, {made.iterations} iterations, "
              f"{1e3 * times[name] / max(made.iterations, 1):.0f} ms per iteration "
              f"({made.solve_status}); build {split['build']:.1f} s, evaluations "
              f"{split['evaluations']:.1f} s, IPOPT (linear solver) "
              f"{split['ipopt']:.1f} s, pinid's own work (problem, events, noise) "
              f"{times[name] - sum(split.values()):.1f} s", flush=True)
    reference = args.configs[0]
    for name in args.configs[1:]:
        print(f"{name} against {reference}: {times[reference] / times[name]:.2f}x faster "
              f"({times[reference]:.1f} s / {times[name]:.1f} s)")


if __name__ == "__main__":
    main()
