"""The six controller gains of the gait paper (section 2.3): foot placement P1, P2 (Eq. 3) and
the swing hip and knee PD gains (Eq. 6), with their units, the identification's bounds and the
physical limits any value must respect."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError, check_number

GAIN_NAMES: tuple[str, ...] = ("P1", "P2", "Kp_hip", "Kd_hip", "Kp_knee", "Kd_knee")
GAIN_UNITS: dict[str, str] = {"P1": "-", "P2": "-", "Kp_hip": "N m/rad", "Kd_hip": "N m s/rad",
                              "Kp_knee": "N m/rad", "Kd_knee": "N m s/rad"}
PAPER_GAIN_BOUNDS: dict[str, tuple[float, float]] = {
    "P1": (-5.0, 5.0), "P2": (-5.0, 5.0),
    "Kp_hip": (500.0, 5000.0), "Kd_hip": (100.0, 1000.0),
    "Kp_knee": (500.0, 5000.0), "Kd_knee": (100.0, 1000.0),
}
"""Gain bounds of the gait paper's identification code."""
GAIN_BOUNDS: dict[str, tuple[float, float]] = dict(PAPER_GAIN_BOUNDS)
"""The defaults of :class:`pinid.identification.Formulation`: the paper's."""
WIDE_GAIN_BOUNDS: dict[str, tuple[float, float]] = {
    "P1": (-5.0, 5.0), "P2": (-5.0, 5.0),
    "Kp_hip": (1.0, 5000.0), "Kd_hip": (1.0, 1000.0),
    "Kp_knee": (1.0, 5000.0), "Kd_knee": (1.0, 1000.0),
}
"""The paper's upper bounds with PD gains down to 1 (N m/rad, N m s/rad), for measured
walking (``pinid identify --gain-bounds wide``): there the paper's lower bounds hold three of
the four swing PD gains on them and cost most of the fit (measured swing knees are nearly
passive)."""


GAIN_LIMITS: dict[str, tuple[float, float]] = {
    "P1": (-10.0, 10.0), "P2": (-10.0, 10.0),
    "Kp_hip": (0.0, 20000.0), "Kd_hip": (0.0, 4000.0),
    "Kp_knee": (0.0, 20000.0), "Kd_knee": (0.0, 4000.0),
}
"""What a :class:`Gains` may hold: P1, P2 (–) within twice the identification's bounds; PD gains
positive (a negative stiffness or damping pushes the leg away from its reference) and at most
four times their bounds' upper ends (20 kN m/rad holds 300 N m, a strong hip's torque, at
0.9° of error)."""


@dataclass(frozen=True)
class Gains:
    """Gains: foot placement P1, P2 (–), swing hip/knee PD (N m/rad, N m s/rad).

    Raises :class:`~pinid.errors.InputError` naming the gain if one is not a finite number
    within :data:`GAIN_LIMITS` (PD gains strictly positive).
    """

    P1: float = 0.7
    P2: float = 0.85
    Kp_hip: float = 1500.0
    Kd_hip: float = 150.0
    Kp_knee: float = 1000.0
    Kd_knee: float = 120.0

    def __post_init__(self) -> None:
        for name in GAIN_NAMES:
            low, high = GAIN_LIMITS[name]
            value = check_number(f"gains.{name}", getattr(self, name), low, high,
                                 GAIN_UNITS[name])
            if name.startswith("K") and value <= 0:
                raise InputError(f"gains.{name}", f"{value:g} is not positive",
                                 f"0 < {name} <= {high:g} {GAIN_UNITS[name]}")
            object.__setattr__(self, name, value)

    def to_array(self) -> np.ndarray:
        return np.array([getattr(self, n) for n in GAIN_NAMES])

    def to_dict(self) -> dict[str, float]:
        return {n: float(getattr(self, n)) for n in GAIN_NAMES}

    @classmethod
    def from_array(cls, values) -> Gains:
        values = np.asarray(values, float).ravel()
        if values.shape != (len(GAIN_NAMES),):
            raise InputError("gains", f"has {values.size} values", ", ".join(GAIN_NAMES))
        return cls(*map(float, values))

    @classmethod
    def from_dict(cls, values: dict) -> Gains:
        """Gains from ``{"P1": ..., ...}``; missing or unknown names are errors."""
        if not isinstance(values, dict):
            raise InputError("gains", f"{type(values).__name__} is not an object",
                             ", ".join(GAIN_NAMES))
        missing = [n for n in GAIN_NAMES if n not in values]
        if missing:
            raise InputError("gains", f"missing {', '.join(missing)}", ", ".join(GAIN_NAMES))
        unknown = sorted(str(n) for n in values if n not in GAIN_NAMES)
        if unknown:
            raise InputError("gains", f"unknown names {', '.join(unknown)}",
                             ", ".join(GAIN_NAMES))
        return cls(**{n: values[n] for n in GAIN_NAMES})


def unrecovered_gains(gains: dict[str, float], standard_errors: dict[str, float | None],
                      truth: dict[str, float],
                      bounds: dict[str, tuple[float, float]] = GAIN_BOUNDS,
                      p_tolerance: float = 0.02, se_factor: float = 3.0) -> list[str]:
    """The gains of an identification that miss the ``truth`` (empty: the truth recovered).

    P1, P2 miss when more than ``p_tolerance`` (relative) off; a PD gain when more than
    ``se_factor`` of its linearised standard errors off, or when it has none. A PD gain at, or
    within 1 % of the range of, a bound never misses: its estimate is cut off there rather than
    spread around the truth. On a synthetic trial pass the errors expected at the truth for its
    noise (:func:`pinid.identification.expected_standard_errors`): a start's own errors scale
    with its RMS, so they are too wide at a poor minimum and too narrow at an overfitting one.
    """
    missed = [n for n in GAIN_NAMES[:2]
              if abs(gains[n] - truth[n]) > p_tolerance * abs(truth[n])]
    for name in GAIN_NAMES[2:]:
        low, high = bounds[name]
        if min(gains[name] - low, high - gains[name]) <= 0.01 * (high - low):
            continue
        error = standard_errors.get(name)
        if error is None or abs(gains[name] - truth[name]) > se_factor * error:
            missed.append(name)
    return missed


def check_true_gains(gains: Gains) -> Gains:
    """``gains``, or an :class:`~pinid.errors.InputError` naming the first gain a synthesis
    refuses: one outside the widest bounds the identification can be given
    (:data:`WIDE_GAIN_BOUNDS`), which it could then not recover, or a P1, P2 that
    is not positive. Positive foot-placement gains are the feedback that keeps the walker
    upright (a step lengthens as the pelvis gets ahead of the stance foot or speeds up), and a
    truth of 0 has no relative error. PD gains below the paper's bounds are allowed: the
    identification reaches them with the wide bounds (``pinid identify --gain-bounds wide``)."""
    for name in GAIN_NAMES:
        low, high = WIDE_GAIN_BOUNDS[name]
        value = getattr(gains, name)
        placement = name in ("P1", "P2")
        if (value <= 0.0 if placement else value < low) or value > high:
            unit = "" if GAIN_UNITS[name] == "-" else f" {GAIN_UNITS[name]}"
            expected = (f"0 < {name} <= {high:g}: positive foot-placement feedback, within "
                        f"the identification's widest bounds, {low:g} to {high:g}" if placement
                        else f"{low:g} to {high:g}{unit}: the identification's widest bounds")
            raise InputError(f"gains.{name}", f"{value:g} is out of range for a synthesis",
                             expected)
    return gains
