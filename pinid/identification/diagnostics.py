"""How far an identification's numbers can be read: gains on their bounds, the fit per joint,
the noise level of the data and the fit's RMS against it.

- :func:`gains_on_bound`: which gains ended on (within :data:`BOUND_TOLERANCE` of) a bound;
  their linearised standard errors mean nothing and are not reported.
- :func:`joint_rms_deg`: the tracking RMS error of each leg joint.
- :func:`noise_level_deg`: the white-noise level of measured angles, from the trial alone.
- :func:`fit_note`: a note when the fit's RMS is far above that noise level.
"""

from __future__ import annotations

import math

import numpy as np

from ..conventions import LEG_JOINTS
from ..errors import InputError
from ..gains import GAIN_NAMES

BOUND_TOLERANCE = 1e-3
"""A gain within this fraction of its bounds' range of a bound is on that bound."""

NOISE_DIFFERENCE_ORDER = 3
"""Order k of the finite differences that :func:`noise_level_deg` reads the noise from."""

NOISE_FACTOR = 2.0
""":func:`fit_note` speaks when the fit's RMS exceeds this multiple of the data's noise."""

NOISE_FLOOR_DEG = 0.05
"""Noise estimates below this (deg) are taken as this: low-passed or noise-free data."""

_MAD_TO_SD = 1.482602218505602
"""Standard deviation of a normal variable over its median absolute deviation."""


def gains_on_bound(gains: dict[str, float], bounds: dict[str, tuple[float, float]],
                   tolerance: float = BOUND_TOLERANCE) -> dict[str, str]:
    """``{gain: "lower" | "upper"}`` for each gain of ``gains`` (its units) within
    ``tolerance`` × (upper − lower) of one of its ``bounds``; gains without bounds are free."""
    if not 0 <= tolerance < 0.5:
        raise InputError("tolerance", f"{tolerance} is out of range", "0 to 0.5")
    flags = {}
    for name in GAIN_NAMES:
        if name not in gains or name not in bounds:
            continue
        low, high = (float(b) for b in bounds[name])
        value, margin = float(gains[name]), tolerance * (high - low)
        if value <= low + margin:
            flags[name] = "lower"
        elif value >= high - margin:
            flags[name] = "upper"
    return flags


def _leg_angles(angles: np.ndarray, what: str) -> np.ndarray:
    angles = np.asarray(angles, float)
    if angles.ndim != 2 or angles.shape[1] != len(LEG_JOINTS):
        raise InputError(what, f"has shape {angles.shape}",
                         f"samples × {len(LEG_JOINTS)} leg joint angles (rad)")
    return angles


def joint_rms_deg(identified: np.ndarray, measured: np.ndarray) -> dict[str, float]:
    """RMS error (deg) of each leg joint; both n × 6 angles (rad) in :data:`LEG_JOINTS`
    order."""
    identified = _leg_angles(identified, "identified")
    measured = _leg_angles(measured, "measured")
    if identified.shape != measured.shape:
        raise InputError("identified", f"has shape {identified.shape}",
                         f"the measured angles' {measured.shape}")
    error = np.degrees(identified - measured)
    return {name: float(np.sqrt(np.mean(error[:, j] ** 2))) for j, name in enumerate(LEG_JOINTS)}


def noise_level_deg(angles: np.ndarray, order: int = NOISE_DIFFERENCE_ORDER) -> dict[str, float]:
    """Standard deviation (deg) of white noise on each leg joint of ``angles`` (n × 6, rad,
    uniformly sampled), from the data alone.

    The ``order``-th differences of white noise of SD σ have SD σ·√C(2k, k), while those of a
    gait signal sampled well above its bandwidth nearly vanish; their median absolute
    deviation, scaled to an SD, ignores the few large differences at impacts.
    """
    angles = _leg_angles(angles, "angles")
    if not 1 <= order <= 6:
        raise InputError("order", f"{order} is out of range", "1 to 6")
    if angles.shape[0] < order + 10:
        raise InputError("angles", f"has {angles.shape[0]} samples",
                         f"at least {order + 10} for differences of order {order}")
    differences = np.diff(np.degrees(angles), n=order, axis=0) / math.sqrt(
        math.comb(2 * order, order))
    spread = np.median(np.abs(differences - np.median(differences, axis=0)), axis=0)
    return {name: float(_MAD_TO_SD * s) for name, s in zip(LEG_JOINTS, spread, strict=True)}


def pooled_deg(per_joint: dict[str, float]) -> float:
    """RMS over the joints of per-joint values (deg): the level of all angles stacked."""
    return float(np.sqrt(np.mean(np.square(list(per_joint.values())))))


def fit_note(rms_deg: float, rms_per_joint_deg: dict[str, float], noise_deg: float,
             factor: float = NOISE_FACTOR) -> str | None:
    """A note when the fit's RMS (deg) exceeds ``factor`` × the data's noise (deg, at least
    :data:`NOISE_FLOOR_DEG`), naming the worst joint; None when it does not."""
    if not (math.isfinite(rms_deg) and math.isfinite(noise_deg)) or noise_deg < 0:
        return None
    if not factor > 0:
        raise InputError("factor", f"{factor} is out of range", "above 0")
    level = max(noise_deg, NOISE_FLOOR_DEG)
    if rms_deg <= factor * level:
        return None
    if noise_deg >= NOISE_FLOOR_DEG:
        against = f"{rms_deg / level:.1f}× the data's noise {noise_deg:.2f}°"
    else:
        against = (f"over {rms_deg / level:.0f}× the data's noise, below "
                   f"{NOISE_FLOOR_DEG:.2f}° as if low-passed")
    worst = ""
    if rms_per_joint_deg:
        joint = max(rms_per_joint_deg, key=rms_per_joint_deg.get)
        worst = f" (worst: {joint} {rms_per_joint_deg[joint]:.2f}°)"
    return (f"note: the fit's RMS {rms_deg:.2f}° is {against}{worst}: the model does not "
            "explain the motion to the noise level")
