"""Bipedal spring-loaded inverted pendulum (Geyer et al. 2006) in normalised units.

Units: leg rest length l0 = 1, mass m = 1, gravity g = 1. Time is in units of sqrt(l0/g),
velocity sqrt(g l0), stiffness m g / l0, energy m g l0 (see :class:`SlipUnits`).

The walker is a point mass at the hip (x, y) on two massless springy legs. A leg on the ground
with its foot at (xf, 0) pushes along the leg with force k (1 - l) when compressed (l < 1).

One step runs from a vertical leg orientation (VLO: hip over the stance foot, x = 0 relative to
that foot) to the next VLO over the new stance foot:

1. single support on the stance leg (stiffness ``k_stance``) until the hip falls through
   l0 sin(alpha) (touchdown of the swing leg held at the touchdown angle ``alpha`` measured from
   the ground; the new foot lands at x + l0 cos(alpha));
2. double support until the trailing leg extends back to l0 (liftoff);
3. single support on the new leg (stiffness ``k_next``) until the hip is over the new foot (VLO).

The discrete state at VLO is Q = (xdot, y, ydot); the inputs of a step are U = (k, alpha). The
step from VLO⁻ to VLO⁺ depends on Q⁻, on the stiffness of the current stance leg (k of U⁻) and on
the new leg's U⁺ = (k⁺, alpha⁺). Everything is event-accurate (``scipy.integrate.solve_ivp``
events with tight tolerances).

A step fails (a *fall*, never an exception) when the walker reverses (xdot <= 0), the hip reaches
the ground, touchdown is impossible (swing foot already below ground at VLO, or the hip never
comes down to the touchdown height), a leg leaves the ground in single support (flight), the
leading leg lifts off during double support, the hip passes the new foot while still in double
support, or a phase exceeds the time limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .errors import SlipInputError

STATE_NAMES = ("xdot", "y", "ydot")
INPUT_NAMES = ("k", "alpha")
EXTENDED_NAMES = STATE_NAMES + INPUT_NAMES

#: integration tolerances used everywhere unless overridden
RTOL = 1e-10
ATOL = 1e-12

FALL_REASONS = (
    "reversal",
    "ground",
    "touchdown_impossible",
    "flight",
    "leading_liftoff",
    "vlo_in_double_support",
    "timeout",
    "invalid_input",  # evaluation only: the controller asked for k <= 0 or alpha outside (0, pi/2)
)


@dataclass(frozen=True)
class SlipUnits:
    """Conversion between normalised and SI units for a walker of mass ``m`` and leg ``l0``."""

    m: float = 80.0  # kg
    l0: float = 1.0  # m
    g: float = 9.81  # m/s^2

    def __post_init__(self):
        for name in ("m", "l0", "g"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise SlipInputError(name, "a finite number > 0", v)

    # to SI
    def velocity_si(self, v):
        return np.asarray(v, dtype=float) * math.sqrt(self.g * self.l0)

    def length_si(self, y):
        return np.asarray(y, dtype=float) * self.l0

    def stiffness_si(self, k):
        return np.asarray(k, dtype=float) * self.m * self.g / self.l0

    def energy_si(self, e):
        return np.asarray(e, dtype=float) * self.m * self.g * self.l0

    def time_si(self, t):
        return np.asarray(t, dtype=float) * math.sqrt(self.l0 / self.g)

    # from SI
    def velocity(self, v_si):
        return np.asarray(v_si, dtype=float) / math.sqrt(self.g * self.l0)

    def length(self, y_si):
        return np.asarray(y_si, dtype=float) / self.l0

    def stiffness(self, k_si):
        return np.asarray(k_si, dtype=float) * self.l0 / (self.m * self.g)

    def energy(self, e_si):
        return np.asarray(e_si, dtype=float) / (self.m * self.g * self.l0)

    def time(self, t_si):
        return np.asarray(t_si, dtype=float) / math.sqrt(self.l0 / self.g)

    def state_si(self, Q):
        """(xdot, y, ydot) normalised -> SI (m/s, m, m/s)."""
        Q = np.asarray(Q, dtype=float)
        s = np.array([math.sqrt(self.g * self.l0), self.l0, math.sqrt(self.g * self.l0)])
        return Q * s

    def input_si(self, U):
        """(k, alpha) normalised -> SI (N/m, rad)."""
        U = np.asarray(U, dtype=float)
        return U * np.array([self.m * self.g / self.l0, 1.0])


@dataclass
class StepResult:
    """Outcome of one VLO-to-VLO step.

    ``Q`` is the next VLO state when ``ok``; otherwise ``fall`` names the failure (one of
    :data:`FALL_REASONS`) and ``Q`` is ``None``.
    """

    ok: bool
    Q: np.ndarray | None
    fall: str | None = None
    duration: float = float("nan")
    t_touchdown: float = float("nan")
    t_liftoff: float = float("nan")
    step_length: float = float("nan")
    trajectory: dict | None = field(default=None, repr=False)


def energy(Q, k) -> float | np.ndarray:
    """Mechanical energy at VLO (normalised): kinetic + potential + stance-spring energy."""
    Q = np.asarray(Q, dtype=float)
    k = np.asarray(k, dtype=float)
    xd, y, yd = Q[..., 0], Q[..., 1], Q[..., 2]
    return 0.5 * (xd**2 + yd**2) + y + 0.5 * k * (1.0 - y) ** 2


def xdot_from_energy(E: float, y: float, ydot: float, k: float) -> float:
    """Forward velocity at VLO with energy ``E`` (normalised); raises if none exists."""
    rest = 2.0 * (E - y - 0.5 * k * (1.0 - y) ** 2) - ydot**2
    if not rest > 0:
        raise SlipInputError("E", f"large enough for y={y:.4g}, ydot={ydot:.4g}, k={k:.4g}", E)
    return math.sqrt(rest)


def _check_inputs(Q, k_stance, k_next, alpha):
    try:
        Q = np.asarray(Q, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SlipInputError("Q", "3 numbers (xdot, y, ydot)", Q) from None
    if Q.shape != (3,):
        raise SlipInputError("Q", "3 numbers (xdot, y, ydot)", Q.tolist())
    if not np.all(np.isfinite(Q)):
        raise SlipInputError("Q", "finite values", Q.tolist())
    for name, v in (("k_stance", k_stance), ("k_next", k_next)):
        if not (np.ndim(v) == 0 and math.isfinite(float(v)) and float(v) > 0):
            raise SlipInputError(name, "a finite stiffness > 0 (normalised m g / l0)", v)
    if not (np.ndim(alpha) == 0 and math.isfinite(float(alpha)) and 0 < float(alpha) < math.pi / 2):
        raise SlipInputError("alpha", "a touchdown angle in (0, pi/2) rad", alpha)
    return Q, float(k_stance), float(k_next), float(alpha)


def _event(fun, direction, terminal=True):
    fun.direction = direction
    fun.terminal = terminal
    return fun


def _single_support(foot_x: float, k: float):
    """Right-hand side of single support on a leg whose foot is at ``foot_x``."""

    def rhs(t, s):
        dx = s[0] - foot_x
        yy = s[1]
        ll = math.sqrt(dx * dx + yy * yy)
        f = k * (1.0 / ll - 1.0)
        return [s[2], s[3], f * dx, f * yy - 1.0]

    return rhs


def _double_support(foot1_x: float, foot2_x: float, k1: float, k2: float):
    """Right-hand side of double support on feet at ``foot1_x`` and ``foot2_x``."""

    def rhs(t, s):
        yy = s[1]
        dx1 = s[0] - foot1_x
        dx2 = s[0] - foot2_x
        l1 = math.sqrt(dx1 * dx1 + yy * yy)
        l2 = math.sqrt(dx2 * dx2 + yy * yy)
        f1 = k1 * (1.0 / l1 - 1.0)
        f2 = k2 * (1.0 / l2 - 1.0)
        return [s[2], s[3], f1 * dx1 + f2 * dx2, (f1 + f2) * yy - 1.0]

    return rhs


def _leg_extension(foot_x: float):
    """Event function: leg length minus rest length (zero at liftoff)."""
    return lambda t, s: math.sqrt((s[0] - foot_x) ** 2 + s[1] ** 2) - 1.0


class _PhaseRunner:
    """Integrates the phases of one step, recording the trajectory when asked."""

    def __init__(self, rtol: float, atol: float, max_phase_time: float, trajectory: bool):
        self.rtol, self.atol, self.max_phase_time = rtol, atol, max_phase_time
        self.trajectory = trajectory
        self.t: list[np.ndarray] = []
        self.state: list[np.ndarray] = []

    def run(self, rhs, s0, t0, events):
        """(index of the first event that fired or None, its time, the state then)."""
        sol = solve_ivp(rhs, (t0, t0 + self.max_phase_time), s0, method="DOP853",
                        rtol=self.rtol, atol=self.atol, events=events)
        if self.trajectory:
            self.t.append(sol.t)
            self.state.append(sol.y)
        for i, te in enumerate(sol.t_events):
            if len(te):
                return i, te[0], sol.y_events[i][0]
        return None, sol.t[-1], sol.y[:, -1]

    def recorded(self):
        if not self.trajectory or not self.t:
            return None
        return {"t": np.concatenate(self.t), "state": np.concatenate(self.state, axis=1)}

    def fail(self, reason: str, t: float) -> StepResult:
        return StepResult(False, None, reason, t, trajectory=self.recorded())


def step(
    Q,
    k_stance: float,
    k_next: float,
    alpha: float,
    *,
    rtol: float = RTOL,
    atol: float = ATOL,
    max_phase_time: float = 10.0,
    y_ground: float = 0.0,
    trajectory: bool = False,
) -> StepResult:
    """Simulate one step from VLO state ``Q`` = (xdot, y, ydot) to the next VLO.

    ``k_stance`` is the stiffness of the current stance leg, ``k_next`` and ``alpha`` the
    stiffness and touchdown angle of the new leg. Falls are returned, not raised.
    """
    Q, k1, k2, a = _check_inputs(Q, k_stance, k_next, alpha)
    xd0, y0, yd0 = Q
    if not xd0 > 0:
        return StepResult(False, None, "reversal", 0.0)
    if not y0 > y_ground:
        return StepResult(False, None, "ground", 0.0)
    if y0 >= 1.0:
        return StepResult(False, None, "flight", 0.0)
    y_td = math.sin(a)
    if y0 < y_td:
        return StepResult(False, None, "touchdown_impossible", 0.0)
    ev_rev = _event(lambda t, s: s[2], -1)
    ev_gnd = _event(lambda t, s: s[1] - y_ground, -1)
    runner = _PhaseRunner(rtol, atol, max_phase_time, trajectory)

    # phase 1: single support on the stance leg (foot at 0)
    ev_td = _event(lambda t, s: s[1] - y_td, -1)
    ev_fl1 = _event(_leg_extension(0.0), 1)
    i, t1, s1 = runner.run(_single_support(0.0, k1), [0.0, y0, xd0, yd0], 0.0,
                           [ev_td, ev_fl1, ev_rev, ev_gnd])
    if i is None:
        return runner.fail("timeout", t1)
    if i != 0:
        return runner.fail(("flight", "reversal", "ground")[i - 1], t1)
    xf2 = s1[0] + math.cos(a)

    # phase 2: double support
    ev_lo = _event(_leg_extension(0.0), 1)
    ev_lo2 = _event(_leg_extension(xf2), 1)
    ev_over = _event(lambda t, s: s[0] - xf2, 1)
    i, t2, s2 = runner.run(_double_support(0.0, xf2, k1, k2), s1, t1,
                           [ev_lo, ev_lo2, ev_over, ev_rev, ev_gnd])
    if i is None:
        return runner.fail("timeout", t2)
    if i != 0:
        reasons = ("leading_liftoff", "vlo_in_double_support", "reversal", "ground")
        return runner.fail(reasons[i - 1], t2)

    # phase 3: single support on the new leg until VLO over it
    ev_vlo = _event(lambda t, s: s[0] - xf2, 1)
    ev_fl2 = _event(_leg_extension(xf2), 1)
    i, t3, s3 = runner.run(_single_support(xf2, k2), s2, t2, [ev_vlo, ev_fl2, ev_rev, ev_gnd])
    if i is None:
        return runner.fail("timeout", t3)
    if i != 0:
        return runner.fail(("flight", "reversal", "ground")[i - 1], t3)
    Qn = np.array([s3[2], s3[1], s3[3]])
    return StepResult(
        True,
        Qn,
        None,
        duration=t3,
        t_touchdown=t1,
        t_liftoff=t2,
        step_length=xf2,
        trajectory=runner.recorded(),
    )


def vlo_map(Q, U_minus, U_plus, **kw) -> StepResult:
    """One step with the extended-state convention: U⁻ = (k⁻, alpha⁻) of the current stance leg,
    U⁺ = (k⁺, alpha⁺) of the new leg. alpha⁻ does not affect the step (the stance foot is under
    the hip at VLO)."""
    U_minus = _as_input(U_minus, "U_minus")
    U_plus = _as_input(U_plus, "U_plus")
    return step(Q, U_minus[0], U_plus[0], U_plus[1], **kw)


def _as_input(U, name):
    try:
        U = np.asarray(U, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SlipInputError(name, "2 numbers (k, alpha)", U) from None
    if U.shape != (2,):
        raise SlipInputError(name, "2 numbers (k, alpha)", U.tolist())
    return U
