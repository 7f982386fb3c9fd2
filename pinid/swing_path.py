"""Swing path generator (gait paper Eq. 4, S2): normalised polynomials of the swing ankle path.

The path is the swing ankle position relative to the pelvis (hip centre), world axes, as a
function of the normalised swing time s = t / T ∈ [0, 1] (``phase`` in code):

    x(s) = x_start + (x_end − x_start) · Σ_{n=1..N} A_n sⁿ,            Σ A_n = 1
    z(s) = z_start + (z_end − z_start) · s  +  L_leg · Σ_{n=1..N} B_n sⁿ,  Σ B_n = 0

x is Eq. 4 literally. The vertical start–end difference is near zero, so a literal Eq. 4 in z
cannot lift the foot; pinid's vertical path is the straight line between the end heights plus
a lift profile (in leg lengths) that vanishes at both ends — fitted to the measured paths the
same way (least squares over all swings with the end-point constraint, scipy ``minimize``).
Both constraints make the polynomial start and end exactly at the measured end points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .kinematics import ankle_relative_to_pelvis

DEFAULT_ORDER = 5


@dataclass(frozen=True)
class SwingPath:
    """Fitted swing path shape: ``forward`` = A_1..A_N (Σ = 1), ``lift`` = B_1..B_N (Σ = 0)."""

    forward: tuple[float, ...]
    lift: tuple[float, ...]

    @property
    def order(self) -> int:
        return len(self.forward)

    def shape(self, phase):
        """(Σ A_n sⁿ, Σ B_n sⁿ) at normalised swing time s = ``phase`` (float, array or CasADi
        symbol)."""
        powers = [phase ** (n + 1) for n in range(self.order)]
        return (sum(a * p for a, p in zip(self.forward, powers, strict=True)),
                sum(b * p for b, p in zip(self.lift, powers, strict=True)))

    def evaluate(self, phase, start, end, leg_length_m: float):
        """Ankle (x, z) relative to the pelvis (m) at normalised swing time ``phase`` for
        start/end points (x, z) (m)."""
        forward, lift = self.shape(phase)
        x = start[0] + (end[0] - start[0]) * forward
        z = start[1] + (end[1] - start[1]) * phase + leg_length_m * lift
        return x, z

    def to_dict(self) -> dict:
        return {"forward": list(self.forward), "lift": list(self.lift)}

    @classmethod
    def from_dict(cls, data: dict) -> SwingPath:
        return cls(tuple(map(float, data["forward"])), tuple(map(float, data["lift"])))


def default_swing_path() -> SwingPath:
    """Minimum-jerk forward profile, smooth lift of 0.06 leg lengths at mid-swing."""
    forward = (0.0, 0.0, 10.0, -15.0, 6.0)  # 10s³ − 15s⁴ + 6s⁵
    lift = tuple(0.06 * 16 * c for c in (0.0, 1.0, -2.0, 1.0, 0.0))  # 16 s²(1−s)²
    return SwingPath(forward, lift)


@dataclass(frozen=True)
class SwingPathFit:
    """Result of :func:`fit_swing_path`: the path and its RMS errors (m) in x and z."""

    path: SwingPath
    rms_x_m: float
    rms_z_m: float


def _design(phase: np.ndarray, order: int) -> np.ndarray:
    return np.column_stack([phase ** (n + 1) for n in range(order)])


def fit_swing_path(
    swings: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    leg_length_m: float,
    order: int = DEFAULT_ORDER,
) -> SwingPathFit:
    """Fit A_n, B_n (S2) to measured swings, each ``(t_s, x_m, z_m)`` relative to the pelvis.

    Minimises Σ_i ∫ (path_i − polynomial_i)² dt over all swings (trapezoidal quadrature) with
    the end-point constraints, by ``scipy.optimize.minimize`` (SLSQP).
    """
    from scipy.optimize import minimize  # imported here: it takes a second to load
    if not 1 <= order <= 12:
        raise InputError("order", f"{order} is out of range", "1 to 12")
    if not swings:
        raise InputError("swings", "is empty", "at least one measured swing")
    rows_x, rows_z, targets_x, targets_z, weights = [], [], [], [], []
    for i, (t, x, z) in enumerate(swings):
        t, x, z = (np.asarray(a, float) for a in (t, x, z))
        if len(t) < 3 or not (len(t) == len(x) == len(z)) or not np.all(np.diff(t) > 0):
            raise InputError(f"swings[{i}]", "needs ≥ 3 increasing samples of equal length",
                             "(t, x, z) arrays")
        phase = (t - t[0]) / (t[-1] - t[0])
        w = np.gradient(t) if len(t) > 1 else np.ones_like(t)  # quadrature weights
        rows_x.append((x[-1] - x[0]) * _design(phase, order))
        targets_x.append(x - x[0])
        rows_z.append(leg_length_m * _design(phase, order))
        targets_z.append(z - z[0] - (z[-1] - z[0]) * phase)
        weights.append(w)
    w = np.concatenate(weights)

    def solve(rows, targets, total):
        design, target = np.vstack(rows), np.concatenate(targets)

        def objective(c):
            r = design @ c - target
            return float(np.sum(w * r * r)), 2 * design.T @ (w * r)

        start = np.full(order, total / order)
        result = minimize(objective, start, jac=True, method="SLSQP",
                          constraints=[{"type": "eq", "fun": lambda c: np.sum(c) - total,
                                        "jac": lambda c: np.ones_like(c)}],
                          options={"maxiter": 500, "ftol": 1e-14})
        residual = design @ result.x - target
        return result.x, float(np.sqrt(np.sum(w * residual**2) / np.sum(w)))

    forward, rms_x = solve(rows_x, targets_x, 1.0)
    lift, rms_z = solve(rows_z, targets_z, 0.0)
    return SwingPathFit(SwingPath(tuple(forward), tuple(lift)), rms_x, rms_z)


def compare_orders(swings, leg_length_m: float, orders=range(1, 7)) -> dict[int, SwingPathFit]:
    """Fit every order in ``orders`` (S2 compares 1–6) and return the fits by order."""
    return {order: fit_swing_path(swings, leg_length_m, order) for order in orders}


def measured_swings(trial, thigh_m: float, shank_m: float):
    """Measured swings ``(t, x, z)`` of a trial: the ankle relative to the pelvis (m) from each
    toe-off to the next heel strike (the input of the paper's S2 fit)."""
    swings = []
    for side in ("r", "l"):
        events = trial.events[side]
        for toe_off in events.toe_off_s:
            later = events.heel_strike_s[events.heel_strike_s > toe_off]
            if len(later) == 0:
                continue
            inside = (trial.time_s >= toe_off) & (trial.time_s <= later[0])
            if inside.sum() < 5:
                continue
            x, z = ankle_relative_to_pelvis(trial.q[inside].T, side, thigh_m, shank_m)
            swings.append((trial.time_s[inside], np.asarray(x, float).ravel(),
                           np.asarray(z, float).ravel()))
    return swings
