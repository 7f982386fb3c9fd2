"""Forward simulation of a GaitModel: stiff integration (scipy Radau) with CasADi Jacobians."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from .errors import InputError, PinidError
from .model import NQ, NU, GaitModel


@dataclass(frozen=True)
class Simulation:
    """Simulated motion: time (s), q (n × 9), v (n × 9), and the integrator's message."""

    time_s: np.ndarray
    q: np.ndarray
    v: np.ndarray
    message: str


def pd_posture_torque(q_target, kp_nm_per_rad: float = 1500.0,
                      kd_nms_per_rad: float = 150.0) -> ca.Function:
    """(t, q, v) → τ (6): PD on the leg joints toward ``q_target`` (9, rad; root ignored)."""
    t, q, v = ca.SX.sym("t"), ca.SX.sym("q", NQ), ca.SX.sym("v", NQ)
    target = np.asarray(q_target, float)[3:]
    tau = kp_nm_per_rad * (target - q[3:]) - kd_nms_per_rad * v[3:]
    return ca.Function("pd_posture", [t, q, v], [tau])


def simulate(
    model: GaitModel,
    q0,
    v0,
    duration_s: float,
    torque: ca.Function | None = None,
    belt_speed_mps: float | Callable[[float], float] = 0.0,
    samples: int = 201,
    rtol: float = 1e-8,
    atol: float = 1e-9,
) -> Simulation:
    """Integrate the model from (q0, v0) for ``duration_s`` seconds.

    ``torque`` is a CasADi Function (t, q, v) → τ (6, N m), default zero. The system is stiff
    (ground contact), so the integrator is implicit (Radau) with an exact CasADi Jacobian.
    """
    if not duration_s > 0:
        raise InputError("duration_s", f"{duration_s!r} is not positive", "> 0 s")
    q0, v0 = np.asarray(q0, float), np.asarray(v0, float)
    if q0.shape != (NQ,) or v0.shape != (NQ,):
        raise InputError("q0/v0", f"shapes {q0.shape}, {v0.shape}", f"({NQ},) each")
    t, y, belt = ca.SX.sym("t"), ca.SX.sym("y", 2 * NQ), ca.SX.sym("belt")
    q, v = y[:NQ], y[NQ:]
    tau = torque(t, q, v) if torque is not None else ca.SX.zeros(NU)
    rhs = ca.vertcat(v, model.forward_dynamics(q, v, tau, belt))
    rhs_function = ca.Function("rhs", [t, y, belt], [rhs])
    jacobian_function = ca.Function("rhs_jac", [t, y, belt], [ca.jacobian(rhs, y)])
    speed = belt_speed_mps if callable(belt_speed_mps) else (lambda _t: belt_speed_mps)

    result = solve_ivp(
        lambda time, state: np.asarray(rhs_function(time, state, speed(time))).ravel(),
        (0.0, duration_s), np.concatenate([q0, v0]), method="Radau",
        t_eval=np.linspace(0.0, duration_s, samples), rtol=rtol, atol=atol,
        jac=lambda time, state: np.asarray(jacobian_function(time, state, speed(time))),
    )
    if not result.success:
        raise PinidError(f"simulation failed: {result.message}")
    return Simulation(result.t, result.y[:NQ].T, result.y[NQ:].T, result.message)
