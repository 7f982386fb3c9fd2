"""Gait events (heel strikes, toe-offs) detected from vertical contact forces.

A leg is in stance while its heel + toe vertical force exceeds a threshold in body weights.
The same threshold defines the contact phases that the closed-loop collocation enforces
(:func:`pinid.closed_loop.build_closed_loop_problem`), so events detected from a solution's
forces give back its phases.
"""

from __future__ import annotations

import numpy as np

from .trial import GaitEvents

CONTACT_THRESHOLD_BW = 0.05
"""Vertical load (body weights) above which a leg counts as in contact: the smooth contact
model has a force tail of a few newtons above the ground."""

MINIMUM_PHASE_S = 0.05
"""Stance or swing spells shorter than this (s) are contact chatter."""


def _crossings(time_s: np.ndarray, load: np.ndarray) -> list[tuple[float, bool]]:
    """(time, is_strike) of each sign change of ``load``, interpolated linearly."""
    crossings = []
    for k in range(len(load) - 1):
        if (load[k] <= 0) != (load[k + 1] <= 0):
            crossing = time_s[k] + (time_s[k + 1] - time_s[k]) * load[k] / (
                load[k] - load[k + 1])
            crossings.append((crossing, bool(load[k + 1] > 0)))
    return crossings


def gait_events(time_s: np.ndarray, grf: np.ndarray, weight_n: float,
                threshold_bw: float = CONTACT_THRESHOLD_BW,
                minimum_phase_s: float = MINIMUM_PHASE_S) -> dict[str, GaitEvents]:
    """Heel strikes and toe-offs (s) from contact forces (8 × n rows of F_x, F_z; N).

    A leg is in stance while its heel + toe vertical force exceeds ``threshold_bw`` body
    weights; stance or swing spells shorter than ``minimum_phase_s`` are merged into their
    neighbours. Crossing times are interpolated linearly between samples.
    """
    events = {}
    for side, (heel, toe) in (("r", (1, 3)), ("l", (5, 7))):
        crossings = _crossings(time_s, (grf[heel] + grf[toe]) / weight_n - threshold_bw)
        merged = True
        while merged:  # drop the shortest spell below the minimum, one at a time
            merged = False
            gaps = [b[0] - a[0] for a, b in zip(crossings, crossings[1:], strict=False)]
            if gaps and min(gaps) < minimum_phase_s:
                i = int(np.argmin(gaps))
                del crossings[i:i + 2]
                merged = True
        strikes = [t for t, is_strike in crossings if is_strike]
        offs = [t for t, is_strike in crossings if not is_strike]
        events[side] = GaitEvents(np.array(strikes), np.array(offs))
    return events
