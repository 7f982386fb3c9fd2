"""Standard NLP test problems: Hock-Schittkowski, an infeasible one, cart-pole.

Each builder returns a :class:`TestProblem` holding the :class:`~backends.nlp.NLP` and what is
known about its solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .nlp import NLP

__all__ = [
    "TestProblem",
    "hs071",
    "hs035",
    "hs076",
    "hs021",
    "rosenbrock",
    "infeasible_disc",
    "cartpole_swingup",
    "cartpole_swingup_stagewise",
    "HS_PROBLEMS",
]

INF = np.inf


@dataclass(frozen=True)
class TestProblem:
    nlp: NLP
    f_star: float | None = None  # known optimal objective
    x_star: np.ndarray | None = None  # known minimiser (if unique)
    feasible: bool = True


def _vars(n):
    x = ca.SX.sym("x", n)
    return x, [x[i] for i in range(n)]


def hs071() -> TestProblem:
    """HS071 (the IPOPT tutorial problem). Nonconvex: indefinite Lagrangian Hessian."""
    x, (x1, x2, x3, x4) = _vars(4)
    nlp = NLP(
        x=x,
        f=x1 * x4 * (x1 + x2 + x3) + x3,
        g=ca.vertcat(x1 * x2 * x3 * x4, ca.sumsqr(x)),
        lbx=np.ones(4), ubx=5 * np.ones(4), x0=np.array([1.0, 5.0, 5.0, 1.0]),
        lbg=np.array([25.0, 40.0]), ubg=np.array([INF, 40.0]), name="hs071",
    )
    return TestProblem(nlp, 17.0140172891563,
                       np.array([1.0, 4.74299963, 3.82114998, 1.37940829]))


def hs035() -> TestProblem:
    """HS035: convex QP with one linear inequality."""
    x, (x1, x2, x3) = _vars(3)
    f = 9 - 8 * x1 - 6 * x2 - 4 * x3 + 2 * x1**2 + 2 * x2**2 + x3**2 + 2 * x1 * x2 + 2 * x1 * x3
    nlp = NLP(
        x=x, f=f, g=x1 + x2 + 2 * x3,
        lbx=np.zeros(3), ubx=np.full(3, INF), x0=np.full(3, 0.5),
        lbg=np.array([-INF]), ubg=np.array([3.0]), name="hs035",
    )
    return TestProblem(nlp, 1.0 / 9.0, np.array([4 / 3, 7 / 9, 4 / 9]))


def hs076() -> TestProblem:
    """HS076: convex QP, three linear inequalities, one active bound."""
    x, (x1, x2, x3, x4) = _vars(4)
    f = (x1**2 + 0.5 * x2**2 + x3**2 + 0.5 * x4**2 - x1 * x3 + x3 * x4
         - x1 - 3 * x2 + x3 - x4)
    g = ca.vertcat(x1 + 2 * x2 + x3 + x4, 3 * x1 + x2 + 2 * x3 - x4, x2 + 4 * x3)
    nlp = NLP(
        x=x, f=f, g=g,
        lbx=np.zeros(4), ubx=np.full(4, INF), x0=np.full(4, 0.5),
        lbg=np.array([-INF, -INF, 1.5]), ubg=np.array([5.0, 4.0, INF]), name="hs076",
    )
    return TestProblem(nlp, -4.681818181818,
                       np.array([0.2727272727, 2.0909090909, 0.0, 0.5454545454]))


def hs021() -> TestProblem:
    """HS021: start (-1, -1) violates both the bounds and the linear inequality."""
    x, (x1, x2) = _vars(2)
    nlp = NLP(
        x=x, f=0.01 * x1**2 + x2**2 - 100, g=10 * x1 - x2,
        lbx=np.array([2.0, -50.0]), ubx=np.array([50.0, 50.0]), x0=np.array([-1.0, -1.0]),
        lbg=np.array([10.0]), ubg=np.array([INF]), name="hs021",
    )
    return TestProblem(nlp, -99.96, np.array([2.0, 0.0]))


def rosenbrock() -> TestProblem:
    """Rosenbrock from (-1.2, 1), unconstrained (m = 0): indefinite Hessian early on."""
    x, (x1, x2) = _vars(2)
    nlp = NLP(
        x=x, f=100 * (x2 - x1**2) ** 2 + (1 - x1) ** 2, g=ca.SX(0, 1),
        lbx=np.full(2, -INF), ubx=np.full(2, INF), x0=np.array([-1.2, 1.0]),
        lbg=np.zeros(0), ubg=np.zeros(0), name="rosenbrock",
        residuals=ca.vertcat(10 * (x2 - x1**2), 1 - x1),
    )
    return TestProblem(nlp, 0.0, np.array([1.0, 1.0]))


def infeasible_disc() -> TestProblem:
    """No feasible point: x1^2 + x2^2 <= 1 and x1 + x2 >= 3."""
    x, (x1, x2) = _vars(2)
    nlp = NLP(
        x=x, f=(x1 - 2) ** 2 + x2**2, g=ca.vertcat(x1**2 + x2**2, x1 + x2),
        lbx=np.full(2, -10.0), ubx=np.full(2, 10.0), x0=np.array([0.5, -0.5]),
        lbg=np.array([-INF, 3.0]), ubg=np.array([1.0, INF]), name="infeasible_disc",
    )
    return TestProblem(nlp, feasible=False)


HS_PROBLEMS = {"hs071": hs071, "hs035": hs035, "hs076": hs076, "hs021": hs021}


def _cartpole_dynamics(m_cart: float, m_pole: float, length: float, gravity: float) -> ca.Function:
    """q = [cart x, pole angle, their rates], u (N) → dq/dt."""
    q = ca.SX.sym("q", 4)
    u = ca.SX.sym("u")
    th, dx, dth = q[1], q[2], q[3]
    s, c = ca.sin(th), ca.cos(th)
    den = m_cart + m_pole * (1 - c**2)
    ddx = (length * m_pole * s * dth**2 + u + m_pole * gravity * c * s) / den
    ddth = -(length * m_pole * c * s * dth**2 + u * c + (m_cart + m_pole) * gravity * s) / (
        length * den
    )
    return ca.Function("f", [q, u], [ca.vertcat(dx, dth, ddx, ddth)])


def cartpole_swingup(
    N: int = 100,
    T: float = 2.0,
    distance: float = 1.0,
    u_max: float = 20.0,
    x_max: float = 2.0,
    m_cart: float = 1.0,
    m_pole: float = 0.3,
    length: float = 0.5,
    gravity: float = 9.81,
    symbolic: type = ca.SX,
) -> TestProblem:
    """Cart-pole swing-up (Kelly 2017 parameters) by backward-Euler direct collocation.

    N nodes q_0..q_{N-1} (q = [cart x, pole angle, their rates], angle 0 hanging down) and
    N-1 controls; x is ordered stage by stage [q_0, u_0, q_1, u_1, ..., q_{N-1}], so
    ``stage_sizes = (5,)*(N-1) + (4,)``.  Defects q_{k+1} - q_k - h f(q_{k+1}, u_k) = 0,
    boundary states fixed by bounds, effort objective sum_k h u_k^2 with residuals
    sqrt(h) u_k.
    """
    if N < 2:
        raise ValueError("N must be >= 2")
    h = T / (N - 1)
    fq = _cartpole_dynamics(m_cart, m_pole, length, gravity)
    q, u, qn = ca.SX.sym("q", 4), ca.SX.sym("u"), ca.SX.sym("qn", 4)
    defect = ca.Function("defect", [q, u, qn], [qn - q - h * fq(qn, u)])

    sym = symbolic
    w = sym.sym("w", 5 * (N - 1) + 4)
    body = ca.reshape(w[: 5 * (N - 1)], 5, N - 1)
    Q = ca.horzcat(body[:4, :], w[5 * (N - 1):])  # 4 x N
    U = body[4, :]  # 1 x N-1
    D = defect.map(N - 1)(Q[:, :-1], U, Q[:, 1:])
    g = ca.vec(D)  # stage-wise: defect k follows stage k
    r = np.sqrt(h) * U.T
    f = ca.sumsqr(r)

    lb_stage = np.array([-x_max, -INF, -INF, -INF, -u_max])
    ub_stage = -lb_stage
    lbx = np.concatenate([np.tile(lb_stage, N - 1), lb_stage[:4]])
    ubx = np.concatenate([np.tile(ub_stage, N - 1), ub_stage[:4]])
    q_start = np.zeros(4)
    q_goal = np.array([distance, np.pi, 0.0, 0.0])
    lbx[:4] = ubx[:4] = q_start
    lbx[-4:] = ubx[-4:] = q_goal
    tau = np.linspace(0.0, 1.0, N)
    Q0 = np.outer(q_start, 1 - tau) + np.outer(q_goal, tau)
    x0 = np.concatenate([np.vstack([Q0[:, :-1], np.zeros((1, N - 1))]).T.ravel(), Q0[:, -1]])
    nlp = NLP(
        x=w, f=f, g=g, lbx=lbx, ubx=ubx, x0=x0,
        lbg=np.zeros(4 * (N - 1)), ubg=np.zeros(4 * (N - 1)),
        residuals=r, stage_sizes=(5,) * (N - 1) + (4,), name=f"cartpole_N{N}",
    )
    return TestProblem(nlp)


def cartpole_swingup_stagewise(N: int = 100, T: float = 2.0, distance: float = 1.0,
                               u_max: float = 20.0, x_max: float = 2.0) -> TestProblem:
    """:func:`cartpole_swingup` in FATROP's form: stage k's controls are (u_k, y_k), y_k the
    next state, its rows the gap x_{k+1} − y_k = 0 and then the backward-Euler defect
    y_k − q_k − h f(y_k, u_k) = 0, which depends on stage k's unknowns only. The same
    optimum as :func:`cartpole_swingup` (its q_{k+1} is y_k here), 4 (N − 1) more unknowns."""
    if N < 2:
        raise ValueError("N must be >= 2")
    h = T / (N - 1)
    fq = _cartpole_dynamics(1.0, 0.3, 0.5, 9.81)
    states = [ca.SX.sym(f"q{k}", 4) for k in range(N)]
    controls = [ca.SX.sym(f"w{k}", 5) for k in range(N - 1)]
    unknowns, rows = [], []
    for k in range(N - 1):
        u, y = controls[k][0], controls[k][1:]
        unknowns += [states[k], controls[k]]
        rows += [states[k + 1] - y, y - states[k] - h * fq(y, u)]
    unknowns.append(states[-1])
    q_start, q_goal = np.zeros(4), np.array([distance, np.pi, 0.0, 0.0])
    state_bound = np.array([x_max, INF, INF, INF])
    control_bound = np.array([u_max, INF, INF, INF, INF])
    lbx = np.concatenate([q_start] + [-control_bound, -state_bound] * (N - 2)
                         + [-control_bound, q_goal])
    ubx = np.concatenate([q_start] + [control_bound, state_bound] * (N - 2)
                         + [control_bound, q_goal])
    path = np.outer(q_start, 1 - np.linspace(0.0, 1.0, N)) + np.outer(
        q_goal, np.linspace(0.0, 1.0, N))
    x0 = np.concatenate([np.concatenate([path[:, k], [0.0], path[:, k + 1]])
                         for k in range(N - 1)] + [path[:, -1]])
    r = np.sqrt(h) * ca.vertcat(*[c[0] for c in controls])
    nlp = NLP(x=ca.vertcat(*unknowns), f=ca.sumsqr(r), g=ca.vertcat(*rows), lbx=lbx, ubx=ubx,
              x0=x0, lbg=np.zeros(8 * (N - 1)), ubg=np.zeros(8 * (N - 1)), residuals=r,
              stage_sizes=(9,) * (N - 1) + (4,), name=f"cartpole_stagewise_N{N}")
    return TestProblem(nlp)
