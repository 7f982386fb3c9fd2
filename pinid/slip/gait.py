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
from scipy.optimize import root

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
    eigenvalues: bool = True,
) -> PeriodicGait:
    """VLO fixed point with fixed inputs (k, alpha) for both legs.

    Exactly one of ``E`` (normalised energy), ``xdot`` or ``y`` selects the gait within the
    one-parameter family (energy is conserved). ``guess`` = (xdot, y, ydot) starts the Newton
    solve (default 0.35, 0.97, 0). ``eigenvalues=False`` skips the stability analysis (the
    eigenvalues are then NaN).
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

    x, rn = _newton2(res, p0, tol)
    if not rn < tol:
        sol = root(res, p0, method="hybr", options={"xtol": 1e-13})
        x, rn = sol.x, float(np.max(np.abs(res(sol.x))))
    if not rn < tol * 100:
        raise NoGaitError(
            f"no periodic gait for k={k:.4g}, alpha={alpha:.4g} "
            f"(E={E}, xdot={xdot}, y={y}); residual {rn:.2e}"
        )
    if not eigenvalues:
        return PeriodicGait(Q=unpack(x), U=np.array([k, alpha], float), E=float(energy(
            unpack(x), k)), eigenvalues=np.full(3, np.nan + 0j), residual=rn)
    return _finish(unpack(x), k, alpha, rn)


def _newton2(res, p0, tol, h=1e-7, maxit=12):
    """Newton with a forward-difference Jacobian for a 2-D fixed-point residual."""
    x = np.array(p0, dtype=float)
    r = res(x)
    for _ in range(maxit):
        rn = float(np.max(np.abs(r)))
        if rn < tol:
            return x, rn
        Jm = np.empty((2, 2))
        for j in range(2):
            d = np.zeros(2)
            d[j] = h
            Jm[:, j] = (res(x + d) - r) / h
        try:
            dx = np.linalg.solve(Jm, -r)
        except np.linalg.LinAlgError:
            return x, rn
        t = 1.0
        for _ in range(8):
            xn = x + t * dx
            rnew = res(xn)
            if np.max(np.abs(rnew)) < rn:
                break
            t *= 0.5
        else:
            return x, rn
        x, r = xn, rnew
    return x, float(np.max(np.abs(r)))


def periodic_gait_near(
    z_target,
    *,
    scale=None,
    bounds=None,
    guess=None,
    maxiter: int = 50,
) -> PeriodicGait:
    """Periodic gait (Q, U) closest to ``z_target`` = (xdot, y, ydot, k, alpha).

    Minimises the scaled distance ||(z - z_target)/scale||² over the periodic set (the same
    inputs for both legs) within ``bounds`` on (y, k, alpha) (default: y < 1, k within ±50 %,
    alpha within ±0.3 rad of the target). The periodic set is three-dimensional (energy is
    conserved, so for given k, alpha the gaits form a one-parameter family); it is parametrised
    by (y, k, alpha), the fixed point's xdot, ydot being solved by Newton for each, and the
    distance is minimised by bounded least squares (the paper used fmincon on the whole state).
    ``bounds``: three (lo, hi) pairs for y, k, alpha.
    """
    from scipy.optimize import least_squares

    zt = np.asarray(z_target, dtype=float).reshape(-1)
    if zt.shape != (5,) or not np.all(np.isfinite(zt)):
        raise SlipInputError("z_target", "5 finite numbers (xdot, y, ydot, k, alpha)", zt)
    s = np.array([0.03, 0.03, 0.01, 3.0, 0.02]) if scale is None else np.asarray(scale, float)
    if bounds is None:
        bounds = [
            (0.5, 0.999),
            (0.5 * zt[3], 1.5 * zt[3]),
            (max(0.3, zt[4] - 0.3), min(1.55, zt[4] + 0.3)),
        ]
    try:
        lo = np.array([float(b[0]) for b in bounds])
        hi = np.array([float(b[1]) for b in bounds])
    except (TypeError, ValueError, IndexError):
        raise SlipInputError("bounds", "3 (lo, hi) pairs for y, k, alpha", bounds) from None
    if lo.shape != (3,) or not np.all(lo < hi):
        raise SlipInputError("bounds", "3 (lo, hi) pairs with lo < hi", bounds)
    g0 = zt if guess is None else np.asarray(guess, float)
    last = {"Q": np.array([g0[0], g0[1], 0.0])}
    cache: dict = {}

    def gait(p):
        key = p.tobytes()
        if key not in cache:
            try:
                gp = fixed_point(p[1], p[2], y=p[0], guess=last["Q"], tol=1e-10,
                                 eigenvalues=False)
                last["Q"] = gp.Q
                cache[key] = gp.Q
            except (NoGaitError, SlipInputError):
                cache[key] = None
        return cache[key]

    def res(p):
        Q = gait(p)
        if Q is None:
            return np.full(5, 1e3)
        return (np.concatenate([Q, p[1:]]) - zt) / s

    p0 = np.clip(np.array([g0[1], g0[3], g0[4]]), lo, hi)
    if gait(p0) is None:
        # the family at these inputs may exist only at other heights
        for yv in np.linspace(lo[0], hi[0], 30):
            last["Q"] = np.array([g0[0], yv, 0.0])
            if gait(np.array([yv, p0[1], p0[2]])) is not None:
                p0 = np.array([yv, p0[1], p0[2]])
                break
        else:
            raise NoGaitError(f"no periodic gait near {zt}")
    sol = least_squares(res, p0, bounds=(lo, hi), diff_step=1e-5, xtol=1e-8, ftol=1e-10,
                        max_nfev=maxiter)
    Q = gait(sol.x)
    if Q is None:
        raise NoGaitError(f"periodic-gait optimisation near {zt} ended off the periodic set")
    return fixed_point(sol.x[1], sol.x[2], y=sol.x[0], guess=Q)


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
