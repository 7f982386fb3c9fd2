"""Stance and swing phases on a time grid, fixed from gait events (not optimised).

A leg swings from a toe-off to the next heel strike. Only complete swings inside the grid are
closed-loop (their start state and duration are known); the rest of the time every joint of
that leg is driven by open-loop torques. A toe-off belongs to the last node at or before it
(still in contact), a heel strike to the first node at or after it (in contact again): a node
is in contact exactly when its load exceeds the detection threshold, so events detected from a
motion's contact forces give back the phases per node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .conventions import SIDES
from .trial import GaitEvents


@dataclass(frozen=True)
class Swing:
    """One closed-loop swing: node indices of toe-off and heel strike (inclusive)."""

    side: str
    start: int
    end: int


@dataclass(frozen=True)
class PhaseSchedule:
    """Per-node swing data of each leg on a uniform grid with step ``h_s``.

    For leg ``side``: ``swinging[side]`` (bool, N), ``start[side]`` (node of the swing's
    toe-off, N), ``progress[side]`` (normalised swing time s = (t − t_off)/T ∈ [0, 1]),
    ``time_left_s[side]`` = t_on − t.
    Outside closed-loop swings the arrays hold zeros.
    """

    h_s: float
    nodes: int
    swings: tuple[Swing, ...]
    swinging: dict[str, np.ndarray]
    start: dict[str, np.ndarray]
    progress: dict[str, np.ndarray]
    time_left_s: dict[str, np.ndarray]
    contact: dict[str, np.ndarray]
    constrained: dict[str, np.ndarray] | None = None
    """Per leg and node: does the closed loop hold the load to the phase there (None: at
    every node)? See :func:`pinid.closed_loop.build_closed_loop_problem`."""

    def torque_active(self) -> np.ndarray:
        """(6 × N) mask of joints driven by open-loop torques (all but swing hip and knee)."""
        active = np.ones((6, self.nodes), bool)
        active[0:2] &= ~self.swinging["r"]
        active[3:5] &= ~self.swinging["l"]
        return active


def phase_schedule(time_s: np.ndarray, events: dict[str, GaitEvents]) -> PhaseSchedule:
    """Closed-loop swings of both legs on the uniform grid ``time_s``."""
    time_s = np.asarray(time_s, float)
    nodes, h = len(time_s), float(time_s[1] - time_s[0])
    swings, swinging, start, progress, left, contact = [], {}, {}, {}, {}, {}
    for side in SIDES:
        contact[side] = contact_flags(time_s, events[side])
        swinging[side] = np.zeros(nodes, bool)
        start[side] = np.zeros(nodes, int)
        progress[side] = np.zeros(nodes)
        left[side] = np.zeros(nodes)
        strikes = np.ceil((events[side].heel_strike_s - time_s[0]) / h - 1e-9).astype(int)
        for toe_off in np.floor((events[side].toe_off_s - time_s[0]) / h + 1e-9).astype(int):
            later = strikes[strikes > toe_off]
            if toe_off < 0 or len(later) == 0 or later[0] >= nodes:
                continue
            end = int(later[0])
            swings.append(Swing(side, int(toe_off), end))
            nodes_in = np.arange(toe_off + 1, end + 1)  # the toe-off node itself is stance
            swinging[side][nodes_in] = True
            start[side][nodes_in] = toe_off
            progress[side][nodes_in] = (nodes_in - toe_off) / (end - toe_off)
            left[side][nodes_in] = (end - nodes_in) * h
    swings.sort(key=lambda s: s.start)
    return PhaseSchedule(h, nodes, tuple(swings), swinging, start, progress, left, contact)


def contact_flags(time_s: np.ndarray, events: GaitEvents) -> np.ndarray:
    """Per node: is the foot on the ground (between a heel strike and the next toe-off)?"""
    changes = sorted([(t, True) for t in events.heel_strike_s]
                     + [(t, False) for t in events.toe_off_s])
    if not changes:
        return np.ones(len(time_s), bool)
    flags = np.empty(len(time_s), bool)
    state = not changes[0][1]  # before the first event: the opposite of what it starts
    cursor = 0
    for k, t in enumerate(time_s):
        # A toe-off at t_k still counts as contact at node k; a heel strike at t_k as contact.
        while cursor < len(changes) and (changes[cursor][0] <= t if changes[cursor][1]
                                         else changes[cursor][0] < t):
            state = changes[cursor][1]
            cursor += 1
        flags[k] = state
    return flags
