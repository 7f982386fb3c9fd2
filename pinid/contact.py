"""Foot–ground contact model of the gait paper (S1): heel and toe points of each foot.

For a contact point at height z (m) moving with velocity (ẋ, ż) (m/s) over a belt whose surface
moves at v_ground = −v_belt (treadmill frame)::

    d   = (sqrt(z² + σ²) − z) / 2                       smooth penetration (m)
    F_z = K_p · d · (1 − K_d · ż)                         more force while moving down (N)
    F_x = −C · F_z · (2 / (1 + exp(−(ẋ − v_ground)/v_0)) − 1)
        = −C · F_z · tanh((ẋ − v_ground) / (2 v_0))       smoothed Coulomb friction (N)

Everything is smooth, so it can sit inside a gradient-based NLP. Works on floats, numpy arrays
and CasADi symbols alike.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import casadi as ca

from .errors import InputError, check_number


@dataclass(frozen=True)
class ContactParameters:
    """Ground contact parameters (gait2d's linear model by default).

    stiffness_npm: K_p (N/m); damping_spm: K_d (s/m); smoothing_m: σ (m);
    friction_coefficient: C (–); friction_velocity_mps: v_0 (m/s).
    """

    stiffness_npm: float = 1e5
    damping_spm: float = 1.0
    smoothing_m: float = 0.002
    friction_coefficient: float = 1.0
    friction_velocity_mps: float = 0.1

    def __post_init__(self) -> None:
        ranges = {
            "stiffness_npm": (1.0, 1e9, "N/m"),
            "damping_spm": (0.0, 100.0, "s/m"),
            "smoothing_m": (1e-6, 0.1, "m"),
            "friction_coefficient": (0.0, 10.0, ""),
            "friction_velocity_mps": (1e-4, 10.0, "m/s"),
        }
        for name, (low, high, unit) in ranges.items():
            object.__setattr__(self, name, check_number(
                f"contact.{name}", getattr(self, name), low, high, unit, InputError))

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def penetration(z, smoothing_m: float):
    """Smooth penetration depth d(z) ≥ 0 (m); ≈ −z for z ≪ −σ and ≈ 0 for z ≫ σ."""
    return (ca.sqrt(z * z + smoothing_m**2) - z) / 2


def contact_force(z, zdot, xdot, belt_speed_mps, params: ContactParameters):
    """(F_x, F_z) in N on one contact point at height z (m), velocity (ẋ, ż) (m/s)."""
    depth = penetration(z, params.smoothing_m)
    normal = params.stiffness_npm * depth * (1 - params.damping_spm * zdot)
    slip = xdot + belt_speed_mps  # ẋ − v_ground with v_ground = −v_belt
    tangential = -params.friction_coefficient * normal * ca.tanh(
        slip / (2 * params.friction_velocity_mps))
    return tangential, normal
