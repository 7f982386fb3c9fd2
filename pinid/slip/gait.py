"""Periodic SLIP gaits (VLO fixed points), step-to-step Jacobians and their eigenvalues.

Extended state z = (xdot, y, ydot, k, alpha) at VLO: the state Q and the inputs U⁻ of the current
stance leg. The linearised one-step map about a periodic gait z* is

    ΔQ⁺ = A Δz⁻ + B ΔU⁺,        A = ∂Q⁺/∂(Q⁻, U⁻)  (3 × 5),   B = ∂Q⁺/∂U⁺  (3 × 2),

computed here by central finite differences of one-step simulations. Energy is conserved by the
SLIP, so ∂Q⁺/∂Q⁻ with fixed inputs always has the neutral eigenvalue 1; the other two decide
the step-to-step stability with fixed inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize, root

from .errors import NoGaitError, SlipInputError
from .model import energy, step, xdot_from_energy


@dataclass
class PeriodicGait:
    """A VLO fixed point with fixed inputs U = (k, alpha) for both legs."""

    Q: np.ndarray  # (3,) xdot, y, ydot
    U: np.ndarray  # (2,) k, alpha
    E: float  # normalised energy
    eigenvalues: np.ndarray  # of dQ+/dQ- with fixed inputs (3, complex, sorted by |.|)
    residual: float

    @property
    def z(self) -> np.ndarray:
        return np.concatenate([self.Q, self.U])

    @property
    def nontrivial_eigenvalues(self) -> np.ndarray:
        """The two eigenvalues left after removing the one closest to the neutral 1."""
        ev = self.eigenvalues
        i = int(np.argmin(np.abs(ev - 1.0)))
        return np.delete(ev, i)

    @property
    def spectral_radius(self) -> float:
        """max |λ| apart from the neutral eigenvalue of energy conservation."""
        return float(np.max(np.abs(self.nontrivial_eigenvalues)))

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0


def _map(Q, k, alpha):
    r = step(Q, k, k, alpha)
    return r.Q if r.ok else None


def state_jacobian(Q, k, alpha, h: float = 1e-5) -> np.ndarray:
    """∂Q⁺/∂Q⁻ (3 × 3) with fixed inputs, central differences."""
    A, _ = jacobians(np.concatenate([np.asarray(Q, float), [k, alpha]]), np.array([k, alpha]), h)
    return A[:, :3]


def jacobians(z, U_plus=None, h: float = 1e-5):
    """Finite-difference A (3 × 5) and B (3 × 2) of the one-step map at z⁻ = (Q⁻, U⁻), U⁺.

    ``U_plus`` defaults to U⁻ (a periodic gait). Raises :class:`NoGaitError` if a perturbed step
    falls.
    """
    z = np.asarray(z, dtype=float).reshape(-1)
    if z.shape != (5,) or not np.all(np.isfinite(z)):
        raise SlipInputError("z", "5 finite numbers (xdot, y, ydot, k, alpha)", z.tolist())
    Up = z[3:].copy() if U_plus is None else np.asarray(U_plus, dtype=float).reshape(2)
    x0 = np.concatenate([z, Up])  # 7 = (Q-, U-, U+)

    def f(x):
        r = step(x[:3], x[3], x[5], x[6])
        if not r.ok:
            raise NoGaitError(f"perturbed step fell ({r.fall}) while differencing at z={z}")
        return r.Q

    D = np.zeros((3, 7))
    for j in range(7):
        if j == 4:  # alpha of the current stance leg has no effect at VLO
            continue
        d = np.zeros(7)
        d[j] = h
        D[:, j] = (f(x0 + d) - f(x0 - d)) / (2 * h)
    return D[:, :5], D[:, 5:]


def _finish(Q, k, alpha, residual, h=1e-5) -> PeriodicGait:
    J = state_jacobian(Q, k, alpha, h)
    ev = np.linalg.eigvals(J)
    ev = ev[np.argsort(np.abs(ev))]
    return PeriodicGait(
        Q=np.asarray(Q, float),
        U=np.array([k, alpha], float),
        E=float(energy(Q, k)),
        eigenvalues=ev,
        residual=float(residual),
    )


def fixed_point(
    k: float,
    alpha: float,
    *,
    E: float | None = None,
    xdot: float | None = None,
    y: float | None = None,
    guess=None,
    tol: float = 1e-11,
) -> PeriodicGait:
    """VLO fixed point with fixed inputs (k, alpha) for both legs.

    Exactly one of ``E`` (normalised energy), ``xdot`` or ``y`` selects the gait within the
    one-parameter family (energy is conserved). ``guess`` = (xdot, y, ydot) starts the Newton
    solve (default 0.35, 0.97, 0).
    """
    given = [v is not None for v in (E, xdot, y)]
    if sum(given) != 1:
        raise SlipInputError("E/xdot/y", "exactly one of them given", given)
    g = np.array([0.35, 0.97, 0.0] if guess is None else guess, dtype=float)
    BIG = 1.0

    if E is not None:

        def unpack(p):
            return np.array([xdot_from_energy(E, p[0], p[1], k), p[0], p[1]])

        p0 = g[[1, 2]]
        idx = [1, 2]
    elif xdot is not None:

        def unpack(p):
            return np.array([xdot, p[0], p[1]])

        p0 = g[[1, 2]]
        idx = [1, 2]
    else:

        def unpack(p):
            return np.array([p[0], y, p[1]])

        p0 = g[[0, 2]]
        idx = [0, 2]

    def res(p):
        try:
            Q = unpack(p)
        except SlipInputError:
            return np.array([BIG, BIG])
        Qn = _map(Q, k, alpha)
        if Qn is None:
            return np.array([BIG, BIG])
        return (Qn - Q)[idx]

    sol = root(res, p0, method="hybr", options={"xtol": 1e-13})
    r = res(sol.x)
    rn = float(np.max(np.abs(r)))
    if not rn < tol * 100:
        raise NoGaitError(
            f"no periodic gait for k={k:.4g}, alpha={alpha:.4g} "
            f"(E={E}, xdot={xdot}, y={y}); residual {rn:.2e}"
        )
    return _finish(unpack(sol.x), k, alpha, rn)


def periodic_gait_near(
    z_target,
    *,
    scale=None,
    bounds=None,
    guess=None,
    maxiter: int = 60,
) -> PeriodicGait:
    """Periodic gait (Q, U) closest to ``z_target`` = (xdot, y, ydot, k, alpha).

    Minimises the scaled distance ||(z - z_target)/scale||² subject to F(Q, U, U) = Q (periodic
    with the same inputs for both legs) and ``bounds`` (5 (lo, hi) pairs; default: y <= 1 and
    the inputs within ±50 % / ±0.3 rad of the target). SLSQP with finite-difference Jacobians.
    """
    zt = np.asarray(z_target, dtype=float).reshape(-1)
    if zt.shape != (5,) or not np.all(np.isfinite(zt)):
        raise SlipInputError("z_target", "5 finite numbers (xdot, y, ydot, k, alpha)", zt)
    s = np.array([0.03, 0.03, 0.01, 3.0, 0.02]) if scale is None else np.asarray(scale, float)
    if bounds is None:
        bounds = [
            (0.05, 2.0),
            (0.5, 0.999),
            (-0.3, 0.3),
            (0.5 * zt[3], 1.5 * zt[3]),
            (max(0.3, zt[4] - 0.3), min(1.55, zt[4] + 0.3)),
        ]
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    z0 = zt.copy() if guess is None else np.asarray(guess, float)
    z0 = np.clip(z0, lo, hi)
    # equality constraint c(z) = F(Q, U, U) - Q = 0 (3 rows, rank 3 thanks to the inputs)
    cache: dict = {}

    def c(z):
        key = z.tobytes()
        if key not in cache:
            try:
                r = step(z[:3], z[3], z[3], z[4])
            except SlipInputError:
                r = None
            cache[key] = (r.Q - z[:3]) if (r is not None and r.ok) else np.full(3, 1.0)
        return cache[key]

    def cjac(z, h=1e-6):
        c0 = c(z)
        C = np.zeros((3, 5))
        for j in range(5):
            d = np.zeros(5)
            d[j] = h
            C[:, j] = (c(z + d) - c0) / h
        return C

    w = 1.0 / s**2

    def obj(z):
        return float(np.sum(w * (z - zt) ** 2))

    def grad(z):
        return 2.0 * w * (z - zt)

    res = minimize(
        obj,
        z0,
        jac=grad,
        method="SLSQP",
        bounds=list(zip(lo, hi, strict=True)),
        constraints=[{"type": "eq", "fun": c, "jac": cjac}],
        options={"maxiter": maxiter, "ftol": 1e-14},
    )
    z = res.x
    if float(np.max(np.abs(c(z)))) > 1e-6:
        raise NoGaitError(f"periodic-gait optimisation near {zt} did not converge ({res.message})")
    # polish on the fixed-point manifold: keep y, k, alpha and solve xdot, ydot exactly
    try:
        return fixed_point(z[3], z[4], y=z[1], guess=z[:3])
    except NoGaitError:
        return _finish(z[:3], z[3], z[4], float(np.max(np.abs(c(z)))))


def table1_gait() -> PeriodicGait:
    """The periodic gait at the paper's Table-1 mean inputs (k = 28.32, alpha = 1.245 rad) and
    mean forward speed xdot = 0.321."""
    return fixed_point(28.32, 1.245, xdot=0.321, guess=[0.321, 0.976, 0.0])


def reference_gait() -> PeriodicGait:
    """k = 14 kN/m, alpha = 69°, m = 80 kg, l0 = 1 m, E = 816 J (g = 9.81)."""
    from .model import SlipUnits

    u = SlipUnits(80.0, 1.0, 9.81)
    return fixed_point(
        float(u.stiffness(14000.0)), math.radians(69.0), E=float(u.energy(816.0)),
        guess=[0.35, 0.97, 0.0],
    )
