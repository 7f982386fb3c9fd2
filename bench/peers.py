"""opty's Park 2004 standing-balance identification, and the same problem in pinid's stack.

opty 1.5 ships ``examples-gallery/advanced/plot_park2004.py``: the full-state-feedback balance
controller (eight gains) of a planar two-body human (legs and torso, ankle and hip joints)
standing on a platform that moves fore and aft is identified from noisy simulated motion, by
direct collocation (midpoint rule, 4,000 nodes over 20 s) solved with IPOPT through cyipopt.
This bench runs that example (in a subprocess, under the interpreter that has opty) and poses
the same NLP in pinid's stack -- a URDF of the same model, Pinocchio's inverse dynamics through
pinid's bridge, the same midpoint collocation as CasADi node functions, ``backends``' IPOPT --
from the same data and the same initial guess, and prints the wall time, IPOPT iterations and
identified gains of each against the example's truth::

    .venv/bin/python bench/peers.py --opty-python /work/peers-venv/bin/python \\
        --opty-examples /tmp/opty-1.5.0/examples-gallery/advanced          # 4,000 nodes
    .venv/bin/python bench/peers.py --nodes 1000 ...                      # a quicker check
    .venv/bin/python bench/peers.py --pinid-only --nodes 1000             # no opty needed

Setting up the peer stack (a bench dependency only, kept out of pinid's venv; cyipopt has no
binary wheel and builds against Debian's IPOPT)::

    apt-get install -y coinor-libipopt-dev liblapack-dev libblas-dev pkg-config
    python3 -m venv /work/peers-venv
    /work/peers-venv/bin/pip install cyipopt opty pydy yeadon symmeplot
    git clone --depth 1 --branch v1.5.0 https://github.com/csu-hmc/opty /tmp/opty-1.5.0

``--opty-examples`` is the folder holding the example's ``model_park2004.py`` and
``JasonYeadonMeas.txt`` (opty's wheel does not ship its examples). The subprocess script
(:data:`OPTY_SCRIPT`) is the example's data generation and identification, adapted (a fixed
seed, timing, no plots), under opty's BSD-2-Clause licence.

The problem, as the example poses it. States x = (θ_a, θ_h, ω_a, ω_h) (rad, rad/s), the ankle
and hip angles from upright and their rates; the platform acceleration a(t) (m/s²) is a known
input; the controller is T = −(S ∘ K) x with the scaled gains K in [0, 1] the unknowns and S the
true gains / 0.5, so K = 0.5 is the truth. Unknowns: the 4 N node states and the 8 gains.
Constraints: midpoint collocation, for k = 0 … N − 2 with x_m = (x_k + x_{k+1})/2,
a_m = (a_k + a_{k+1})/2 and h = duration/(N − 1)::

    (q_{k+1} − q_k)/h − u_m = 0
    rnea((0, q_m), (0, u_m), (a_m, (u_{k+1} − u_k)/h))[joints] − T(x_m) = 0

Objective: h Σ ‖x − x_measured‖² over all nodes. Initial guess: the measured states and the
example's gain guess S ∘ K_true, which lies outside [0, 1]: IPOPT moves it inside its bounds
(``bound_push``), so both solvers start the gains at 0.99, about twice the truth.

How the moving platform enters pinid's model: the URDF's root is a prismatic x joint (the
platform, massless) carrying the ankle and hip revolutes, so Pinocchio's RNEA takes the
platform's acceleration in the root's slot of ``a`` and returns the joint torques that produce
the joint accelerations while the platform accelerates; the root's own row (the force the
platform supplies) is dropped. The platform's position and speed do not enter (a translating
frame adds only the inertial force of its acceleration), so both are zero.

opty runs as the example has it: it gives IPOPT no Hessian, so cyipopt selects the
limited-memory (L-BFGS) approximation. pinid's IPOPT backend uses the exact Hessian of the
Lagrangian (node by node, :mod:`backends.separable`; ``--hessian limited-memory`` for opty's
choice) and the options pinid solves its closed loops with
(:data:`pinid.closed_loop.IPOPT_OPTIONS`). IPOPT's tolerance is its default, 1e-8, in both.

"solve" is IPOPT alone: the fastest of ``--repeat`` solves from the same start after the first
(the same iterations each time; CPU time beside it, as the machine may be shared); "total" is
the build and the first solve; "build" is the rest of the total (opty: deriving the equations
with SymPy and compiling its Cython constraint functions; pinid: the URDF's CasADi functions,
the NLP and the solver, with compiled node derivatives cached on disk, which ``--cold``
empties).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio

sys.path.append(str(Path(__file__).resolve().parents[1]))  # after an installed pinid

from backends import NLP, get_backend  # noqa: E402
from backends.separable import NodeGroup, SeparableRows  # noqa: E402
from pinid.bridge import ModelFunctions, build_functions  # noqa: E402
from pinid.closed_loop import IPOPT_OPTIONS  # noqa: E402

TRUE_GAINS = np.array([[950.0, 175.0, 185.0, 50.0],
                       [45.0, 290.0, 60.0, 26.0]])
"""The example's full-state-feedback gains (rows: ankle, hip torque; columns: θ_a, θ_h, ω_a,
ω_h; N m/rad and N m s/rad), from Park, Horak and Kuo (2004)."""
UNSCALED_GAIN = 0.5
"""The scaled gain K of the truth: S = TRUE_GAINS / UNSCALED_GAIN."""
GAIN_NAMES = tuple(f"k_{i}{j}" for i in range(2) for j in range(4))
FREQUENCY_NUMBERS = (7, 11, 16, 25, 38, 61, 103, 131, 151, 181, 313, 523)
"""The platform's sum of sines: ω = 2π n / 240 rad/s for these n."""
PLATFORM_STD_M = 0.02
PROCESS_NOISE_STD_RAD = np.deg2rad(1.0)
MEASUREMENT_NOISE_STD = np.deg2rad(0.25)
"""Standard deviation of the noise on the measured states (rad, rad/s) and the measured
platform acceleration (m/s², the example's choice of the same number)."""
EXAMPLE_NODES = 4000
EXAMPLE_DURATION_S = 20.0


@dataclass(frozen=True)
class Park2004Body:
    """The example's two-body model (yeadon's ``JasonYeadonMeas.txt``), SI units."""

    leg_length_m: float = 0.878
    leg_com_m: float = 0.5715983152736843
    torso_com_m: float = 0.3144918235286859
    leg_mass_kg: float = 32.12595518400256
    torso_mass_kg: float = 48.830566595091696
    leg_inertia_kgm2: float = 1.7991738234932386
    torso_inertia_kgm2: float = 2.4811635063274338
    gravity_mps2: float = 9.81

    @classmethod
    def from_values(cls, values) -> Park2004Body:
        """From opty's parameter order (l_L, d_L, d_T, m_L, m_T, I_L, I_T, g)."""
        return cls(*(float(v) for v in values))


def park2004_urdf(body: Park2004Body) -> str:
    """URDF of the model: world → prismatic x (platform) → revolute ankle → legs → revolute
    hip → torso, both revolutes about −y so that positive angles tilt backwards (−x) as
    opty's rotations about its +z do; its +y (up) is Pinocchio's +z."""
    robot = ET.Element("robot", name="park2004")
    big = {"lower": "-3.14159", "upper": "3.14159", "effort": "1e6", "velocity": "1e3"}

    def link(name: str, mass: float = 0.0, com_z: float = 0.0, inertia: float = 0.0) -> None:
        element = ET.SubElement(robot, "link", name=name)
        if mass:
            inertial = ET.SubElement(element, "inertial")
            ET.SubElement(inertial, "origin", xyz=f"0 0 {com_z!r}", rpy="0 0 0")
            ET.SubElement(inertial, "mass", value=repr(mass))
            ET.SubElement(inertial, "inertia", ixx=repr(inertia), ixy="0", ixz="0",
                          iyy=repr(inertia), iyz="0", izz=repr(inertia))

    def joint(name: str, kind: str, parent: str, child: str, axis: str, z: float = 0.0):
        element = ET.SubElement(robot, "joint", name=name, type=kind)
        ET.SubElement(element, "parent", link=parent)
        ET.SubElement(element, "child", link=child)
        ET.SubElement(element, "origin", xyz=f"0 0 {z!r}", rpy="0 0 0")
        ET.SubElement(element, "axis", xyz=axis)
        ET.SubElement(element, "limit", big)

    link("world")
    link("platform")
    link("legs", body.leg_mass_kg, body.leg_com_m, body.leg_inertia_kgm2)
    link("torso", body.torso_mass_kg, body.torso_com_m, body.torso_inertia_kgm2)
    joint("platform", "prismatic", "world", "platform", "1 0 0")
    joint("ankle", "revolute", "platform", "legs", "0 -1 0")
    joint("hip", "revolute", "legs", "torso", "0 -1 0", body.leg_length_m)
    return ET.tostring(robot, encoding="unicode")


def model_functions(body: Park2004Body) -> ModelFunctions:
    """Pinocchio's CasADi Functions of the model (gravity −``gravity_mps2`` along z)."""
    functions = build_functions(park2004_urdf(body))
    if functions.joint_names != ("platform", "ankle", "hip"):
        raise RuntimeError(f"unexpected joints {functions.joint_names}")
    if abs(functions.gravity[2] + body.gravity_mps2) > 1e-12:
        raise RuntimeError(f"bridge gravity {functions.gravity} is not {body.gravity_mps2} m/s²")
    return functions


def joint_torques(functions: ModelFunctions, q, u, a_platform, udot):
    """Ankle and hip torques (N m) that give joint accelerations ``udot`` at (q, u) while the
    platform accelerates at ``a_platform`` (m/s²): RNEA's joint rows."""
    tau = functions.rnea(ca.vertcat(0, q), ca.vertcat(0, u),
                         ca.vertcat(a_platform, udot))
    return tau[1:]


def forward_function(functions: ModelFunctions) -> ca.Function:
    """(x (4), a_platform, T (2)) → ẋ: the joints' forward dynamics on the moving platform,
    M_jj⁻¹ (T − rnea(q, u, (a, 0))_j) with M_jj the joints' block of CRBA's mass matrix."""
    x, a, torque = ca.SX.sym("x", 4), ca.SX.sym("a"), ca.SX.sym("T", 2)
    q, u = x[:2], x[2:]
    bias = joint_torques(functions, q, u, a, ca.SX.zeros(2))
    mass = functions.crba(ca.vertcat(0, q))[1:, 1:]
    return ca.Function("park2004_forward", [x, a, torque],
                       [ca.vertcat(u, ca.solve(mass, torque - bias))])


@dataclass
class Park2004Data:
    """Measured trial (rows are nodes): states x (N × 4, rad and rad/s), platform
    acceleration (m/s²), and the initial guess of the NLP's unknowns (opty's order)."""

    time_s: np.ndarray
    accel_mps2: np.ndarray
    accel_meas_mps2: np.ndarray
    x: np.ndarray
    x_meas: np.ndarray
    process_noise: np.ndarray
    initial_guess: np.ndarray

    def save(self, path: str | os.PathLike) -> None:
        np.savez(path, **asdict(self))

    @classmethod
    def load(cls, path: str | os.PathLike) -> Park2004Data:
        with np.load(path) as stored:
            return cls(**{name: np.asarray(stored[name]) for name in cls.__dataclass_fields__})


def example_initial_guess(x_meas: np.ndarray) -> np.ndarray:
    """The example's guess: measured states (state by state) then S ∘ K_true for the scaled
    gains (outside their [0, 1] bounds; IPOPT moves them to 0.99)."""
    scale = TRUE_GAINS / UNSCALED_GAIN
    return np.hstack((x_meas.T.ravel(), (scale * TRUE_GAINS).ravel()))


def simulate_data(nodes: int = EXAMPLE_NODES, duration_s: float = EXAMPLE_DURATION_S,
                  seed: int = 0, body: Park2004Body = Park2004Body(),
                  noise: bool = True) -> Park2004Data:
    """The example's data made with pinid's model: the same random draws in the same order
    from the legacy generator seeded with ``seed`` (process noise, platform phases, platform
    acceleration noise, measurement noise), the closed loop integrated by ``odeint`` with the
    reference noise linearly interpolated. ``noise=False`` keeps the draws but zeroes the noise
    (the platform's phases still come from the generator)."""
    from scipy.integrate import odeint

    rng = np.random.RandomState(seed)
    time_s = np.linspace(0.0, duration_s, num=nodes)
    process_noise = rng.normal(scale=PROCESS_NOISE_STD_RAD, size=(nodes, 4))
    frequency = 2.0 * np.pi * np.array(FREQUENCY_NUMBERS, float) / 240.0
    phase = 2.0 * np.pi * rng.random_sample(len(frequency))
    amplitude = PLATFORM_STD_M / 2.0
    accel = -(amplitude * frequency**2 * np.sin(np.outer(time_s, frequency) + phase)).sum(1)
    accel_noise = rng.normal(scale=MEASUREMENT_NOISE_STD, size=accel.shape)
    if not noise:
        process_noise[:] = 0.0
    # CasADi's buffer interface: a call costs microseconds instead of the ~100 µs of a
    # Function call on NumPy arguments, and odeint calls the right-hand side ~50 times a node.
    forward = forward_function(model_functions(body))
    packed = ca.SX.sym("in", 7)
    one = ca.Function("forward_packed", [packed],
                      [forward(packed[:4], packed[4], packed[5:])]).expand()
    buffer, evaluate = one.buffer()
    argument, value = np.zeros(7), np.zeros(4)
    buffer.set_arg(0, memoryview(argument))
    buffer.set_res(0, memoryview(value))
    step = time_s[1] - time_s[0]

    def rhs(x, t):
        k = min(int(t / step), nodes - 2)
        weight = min(max(t / step - k, 0.0), 1.0)
        reference = (1 - weight) * process_noise[k] + weight * process_noise[k + 1]
        argument[:4] = x
        argument[4] = (1 - weight) * accel[k] + weight * accel[k + 1]
        argument[5:] = TRUE_GAINS @ (reference - x)
        evaluate()
        return value.copy()

    x = odeint(rhs, np.zeros(4), time_s)
    x_noise = rng.normal(scale=MEASUREMENT_NOISE_STD, size=x.shape)
    if not noise:
        accel_noise[:] = 0.0
        x_noise[:] = 0.0
    x_meas = x + x_noise
    return Park2004Data(time_s, accel, accel + accel_noise, x, x_meas, process_noise,
                        example_initial_guess(x_meas))


def _node_function(functions: ModelFunctions, h: float) -> ca.Function:
    """(z = (x_k, x_k+1, K) (16), d = (a_k, a_k+1) (2)) → the interval's 4 midpoint defects."""
    z, d = ca.SX.sym("z", 16), ca.SX.sym("d", 2)
    x0, x1, scaled = z[:4], z[4:8], z[8:]
    middle, rate = (x0 + x1) / 2, (x1 - x0) / h
    gains = ca.reshape(scaled, 4, 2).T * ca.DM(TRUE_GAINS / UNSCALED_GAIN)
    torque = -ca.mtimes(gains, middle)
    dynamic = joint_torques(functions, middle[:2], middle[2:], (d[0] + d[1]) / 2, rate[2:])
    return ca.Function("park2004_midpoint", [z, d],
                       [ca.vertcat(rate[:2] - middle[2:], dynamic - torque)])


@dataclass(frozen=True)
class Park2004Problem:
    nlp: NLP
    nodes: int

    def gains(self, x: np.ndarray) -> np.ndarray:
        """Identified gains (2 × 4, N m/rad, N m s/rad) from a solution vector."""
        scaled = np.asarray(x, float)[4 * self.nodes:].reshape(2, 4)
        return scaled * TRUE_GAINS / UNSCALED_GAIN


def build_problem(data: Park2004Data, body: Park2004Body = Park2004Body()) -> Park2004Problem:
    """The example's NLP in pinid's stack: unknowns in opty's order (each state's N nodes, then
    the 8 scaled gains, bounded to [0, 1]); the midpoint rows as one node function mapped over
    the N − 1 intervals (:class:`backends.separable.SeparableRows`)."""
    nodes = len(data.time_s)
    h = float(data.time_s[1] - data.time_s[0])
    functions = model_functions(body)
    x = ca.MX.sym("x", 4 * nodes + 8)
    states = ca.reshape(x[:4 * nodes], nodes, 4).T
    scaled = x[4 * nodes:]
    inputs = ca.vertcat(states[:, :-1], states[:, 1:], ca.repmat(scaled, 1, nodes - 1))
    accel = np.asarray(data.accel_meas_mps2, float)
    rows = SeparableRows([NodeGroup(_node_function(functions, h), inputs,
                                    np.vstack((accel[:-1], accel[1:])))])
    error = states - ca.DM(np.asarray(data.x_meas, float).T)
    lower = np.r_[np.full(4 * nodes, -np.inf), np.zeros(8)]
    upper = np.r_[np.full(4 * nodes, np.inf), np.ones(8)]
    nlp = NLP(x=x, f=h * ca.sumsqr(error), g=rows.expression(), lbx=lower, ubx=upper,
              x0=np.asarray(data.initial_guess, float), lbg=np.zeros(rows.m),
              ubg=np.zeros(rows.m), residuals=np.sqrt(h) * ca.vec(error), separable=rows,
              name="park2004")
    return Park2004Problem(nlp, nodes)


def identify(data: Park2004Data, body: Park2004Body = Park2004Body(),
             options: dict | None = None, repeat: int = 1) -> dict:
    """Solve the identification with pinid's IPOPT backend (``options``: its options).

    The backend builds its solver inside its first ``solve``; ``repeat`` more solves from the
    same start with the built solver (the same iterations) time IPOPT alone (the fastest is
    kept, so a busy machine's pauses count less), and the build is the difference."""
    start = time.perf_counter()
    problem = build_problem(data, body)
    nlp_s = time.perf_counter() - start
    backend = get_backend("ipopt", **(options or {}))
    result = backend.solve(problem.nlp)
    total = time.perf_counter() - start
    walls, cpus = [], []
    for _ in range(max(1, repeat)):
        cpu = time.process_time()
        again = backend.solve(problem.nlp)
        cpus.append(time.process_time() - cpu)
        walls.append(again.wall_time_s)
        if again.iterations != result.iterations:
            raise RuntimeError(f"a repeated solve took {again.iterations} iterations, the "
                               f"first {result.iterations}: the build cannot be split off")
    return {"build_s": total - min(walls), "nlp_s": nlp_s, "solve_s": min(walls),
            "solve_cpu_s": min(cpus), "total_s": total, "iterations": result.iterations,
            "converged": result.converged, "status": result.message,
            "objective": result.objective, "gains": problem.gains(result.x).ravel().tolist(),
            "unknowns": problem.nlp.n, "constraints": problem.nlp.m,
            "options": dict(options or {})}


OPTY_SCRIPT = r'''
# Adapted from opty 1.5.0, examples-gallery/advanced/plot_park2004.py: a fixed seed, timing and no
# plots (opty records the objective at iteration 0 and at each iteration). Copyright (c)
# 2014-2025, opty authors. All rights reserved. Redistribution and use in source and binary forms,
# with or without modification, are permitted provided that the following conditions are met: 1.
# Redistributions of source code must retain the above copyright notice, this list of conditions
# and the following disclaimer. 2. Redistributions in binary form must reproduce the above
# copyright notice, this list of conditions and the following disclaimer in the documentation
# and/or other materials provided with the distribution. THIS SOFTWARE IS PROVIDED BY THE
# COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS" AND ANY EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT
# NOT LIMITED TO, THE IMPLIED WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE
# ARE DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDER OR CONTRIBUTORS BE LIABLE FOR ANY DIRECT,
# INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR CONSEQUENTIAL DAMAGES (INCLUDING, BUT NOT LIMITED
# TO, PROCUREMENT OF SUBSTITUTE GOODS OR SERVICES; LOSS OF USE, DATA, OR PROFITS; OR BUSINESS
# INTERRUPTION) HOWEVER CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER IN CONTRACT, STRICT
# LIABILITY, OR TORT (INCLUDING NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT OF THE USE OF THIS
# SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.
import json, sys, time
import numpy as np
from opty import Problem
from opty.utils import sum_of_sines
from scipy.integrate import odeint
from model_park2004 import PlanarStandingHumanOnMovingPlatform

num_nodes, duration, seed = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
data_path, result_path, repeat = sys.argv[4], sys.argv[5], int(sys.argv[6])
np.random.seed(seed)
start = time.perf_counter()
h = PlanarStandingHumanOnMovingPlatform(unscaled_gain=0.5)
h.derive()
eom = h.first_order_implicit()
derive_s = time.perf_counter() - start
interval = duration/(num_nodes - 1)
time_s = np.linspace(0.0, duration, num=num_nodes)
process_noise = np.random.normal(scale=np.deg2rad(1.0), size=(len(time_s), 4))
nums = [7, 11, 16, 25, 38, 61, 103, 131, 151, 181, 313, 523]
freq = 2.0*np.pi*np.array(nums, dtype=float)/240.0
pos, vel, accel = sum_of_sines(0.02, freq, time_s)
accel_meas = accel + np.random.normal(scale=np.deg2rad(0.25), size=accel.shape)
rhs, r, p = h.closed_loop_ode_func(time_s, process_noise, accel)
x = odeint(rhs, np.zeros(4), time_s, args=(r, p))
x_meas = x + np.random.normal(scale=np.deg2rad(0.25), size=x.shape)
x_meas_vec = x_meas.T.flatten()


def obj(free):
    return interval*np.sum((x_meas_vec - free[:4*num_nodes])**2)


def obj_grad(free):
    grad = np.zeros_like(free)
    grad[:4*num_nodes] = 2.0*interval*(free[:4*num_nodes] - x_meas_vec)
    return grad


bounds = {g: (0.0, 1.0) for g in h.gain_symbols}
start = time.perf_counter()
prob = Problem(obj, obj_grad, eom, h.states(), num_nodes, interval,
               known_parameter_map=h.closed_loop_par_map,
               known_trajectory_map={h.specified['platform_acceleration']: accel_meas},
               bounds=bounds, time_symbol=h.time, integration_method='midpoint')
build_s = time.perf_counter() - start
initial_guess = np.hstack((x_meas_vec,
                           (h.gain_scale_factors*h.numerical_gains).flatten()))
np.savez(data_path, time_s=time_s, accel_mps2=accel, accel_meas_mps2=accel_meas, x=x,
         x_meas=x_meas, process_noise=process_noise, initial_guess=initial_guess)
start = time.perf_counter()
solution, info = prob.solve(initial_guess)
first_s = time.perf_counter() - start
iterations = len(prob.obj_value) - 1
walls, cpus = [], []
for _ in range(repeat):
    recorded = len(prob.obj_value)
    start, cpu = time.perf_counter(), time.process_time()
    prob.solve(initial_guess)
    walls.append(time.perf_counter() - start)
    cpus.append(time.process_time() - cpu)
    assert len(prob.obj_value) - recorded - 1 == iterations, "a repeated solve differs"
solve_s = min(walls) if walls else first_s
xs, rs, ps = prob.parse_free(solution)
import cyipopt, opty
json.dump({"derive_s": derive_s, "build_s": derive_s + build_s, "solve_s": solve_s,
           "solve_cpu_s": min(cpus) if cpus else float("nan"),
           "total_s": derive_s + build_s + first_s, "iterations": iterations,
           "converged": int(info["status"]) in (0, 1), "status": info["status_msg"].decode(),
           "objective": float(info["obj_val"]),
           "gains": (h.gain_scale_factors.flatten()*ps).tolist(),
           "true_gains": h.numerical_gains.flatten().tolist(),
           "body": [float(v) for v in h.open_loop_par_map.values()],
           "unknowns": int(prob.num_free), "constraints": int(prob.num_constraints),
           "versions": {"opty": opty.__version__, "cyipopt": cyipopt.__version__,
                        "IPOPT": ".".join(str(v) for v in cyipopt.IPOPT_VERSION)}},
          open(result_path, "w"))
'''


def opty_problem(python: str) -> str | None:
    """Why ``python`` cannot run opty's side (one line), or None if it can."""
    try:
        done = subprocess.run([python, "-c", "import opty, cyipopt, pydy, yeadon"],
                              capture_output=True, text=True)
    except OSError as error:
        return f"{python} cannot be run ({error.strerror})"
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines()
        return f"{python} cannot import opty's stack ({lines[-1] if lines else 'no output'})"
    return None


def run_opty(python: str, examples: Path, nodes: int, duration_s: float, seed: int,
             workdir: Path, repeat: int = 1) -> tuple[dict, Path]:
    """Run :data:`OPTY_SCRIPT` under ``python`` in ``examples``; (its result, its data file)."""
    data_path, result_path = workdir / "park2004_data.npz", workdir / "opty_result.json"
    log_path = workdir / "opty_ipopt.log"
    start = time.perf_counter()
    with open(log_path, "w") as log:
        done = subprocess.run([python, "-c", OPTY_SCRIPT, str(nodes), repr(duration_s),
                               str(seed), str(data_path), str(result_path), str(repeat)],
                              cwd=examples, stdout=log, stderr=subprocess.STDOUT)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        tail = log_path.read_text(errors="replace").strip().splitlines()[-1:]
        raise SystemExit(f"peers: opty's run failed ({tail[0] if tail else 'no output'}); "
                         f"see {log_path}")
    result = json.loads(result_path.read_text())
    result["process_s"] = wall
    return result, data_path


def _errors(gains) -> np.ndarray:
    return 100.0 * (np.asarray(gains) - TRUE_GAINS.ravel()) / TRUE_GAINS.ravel()


def print_table(nodes: int, duration_s: float, seed: int, pinid: dict, opty: dict | None,
                data_check: float | None) -> None:
    print(f"\nPark 2004 standing-balance identification: {nodes} nodes over {duration_s:g} s, "
          f"seed {seed}; {pinid['unknowns']} unknowns, {pinid['constraints']} constraints")
    columns = [("opty " + opty["versions"]["opty"], opty)] if opty else []
    columns.append(("pinid", pinid))
    print(f"{'':22s}" + "".join(f"{name:>16s}" for name, _ in columns))
    for label, key, form in (("build (s)", "build_s", "{:.2f}"),
                             ("solve: IPOPT (s)", "solve_s", "{:.2f}"),
                             ("solve: CPU (s)", "solve_cpu_s", "{:.2f}"),
                             ("total (s)", "total_s", "{:.2f}"),
                             ("IPOPT iterations", "iterations", "{:d}"),
                             ("objective", "objective", "{:.6g}")):
        print(f"{label:22s}" + "".join(f"{form.format(r[key]):>16s}" for _, r in columns))
    print(f"{'converged':22s}" + "".join(f"{str(r['converged']):>16s}" for _, r in columns))
    if opty:
        print(f"opty / pinid: solve {opty['solve_s'] / pinid['solve_s']:.2f}x (CPU "
              f"{opty['solve_cpu_s'] / pinid['solve_cpu_s']:.2f}x), "
              f"total {opty['total_s'] / pinid['total_s']:.2f}x")
    header = f"\n{'gain':6s}{'truth':>9s}" + "".join(f"{name:>16s}{'error %':>9s}"
                                                       for name, _ in columns)
    print(header)
    for index, name in enumerate(GAIN_NAMES):
        line = f"{name:6s}{TRUE_GAINS.ravel()[index]:9.1f}"
        for _, r in columns:
            line += f"{r['gains'][index]:16.2f}{_errors(r['gains'])[index]:9.2f}"
        print(line)
    line = f"{'|err| mean':15s}" + "".join(f"{'':16s}{np.abs(_errors(r['gains'])).mean():9.2f}"
                                          for _, r in columns)
    print(line)
    if opty:
        difference = 100 * np.abs(np.array(pinid["gains"]) / np.array(opty["gains"]) - 1).max()
        print(f"largest gain difference pinid vs opty: {difference:.3g} %")
    print(f"pinid's backend options: {pinid['options']}")
    versions = f"pinid: casadi {ca.__version__}, pinocchio {pinocchio.__version__}"
    if opty:
        versions = (f"opty {opty['versions']['opty']}, cyipopt {opty['versions']['cyipopt']}, "
                    f"IPOPT {opty['versions']['IPOPT']}; " + versions)
    print(versions)
    if data_check is not None:
        print(f"pinid's model simulating the same draws: largest state difference from opty's "
              f"simulation {data_check:.2g} (rad, rad/s)")


def _option_value(text: str) -> int | float | str:
    """An IPOPT option's value: an int, else a float, else the text."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--nodes", type=int, default=EXAMPLE_NODES)
    parser.add_argument("--duration", type=float, default=EXAMPLE_DURATION_S,
                        help="trial duration (s)")
    parser.add_argument("--seed", type=int, default=0, help="legacy NumPy seed of the draws")
    parser.add_argument("--repeat", type=int, default=3,
                        help="IPOPT solves timed after the first, from the same start; the "
                             "fastest is reported (each side's first solve is in its total)")
    parser.add_argument("--opty-python", default=sys.executable,
                        help="interpreter with opty, cyipopt, pydy and yeadon (default: this "
                             "one)")
    parser.add_argument("--opty-examples", type=Path,
                        help="folder with opty's model_park2004.py and JasonYeadonMeas.txt")
    parser.add_argument("--pinid-only", action="store_true",
                        help="simulate the data with pinid's model and solve pinid's side only")
    parser.add_argument("--hessian", choices=("exact", "limited-memory"), default="exact",
                        help="pinid's IPOPT Hessian")
    parser.add_argument("--ipopt-option", action="append", default=[], metavar="NAME=VALUE",
                        help="an IPOPT option for pinid's side (repeatable), e.g. "
                             "mu_strategy=adaptive")
    parser.add_argument("--expand", action="store_true",
                        help="pinid: evaluate f and g on the expanded SX graph")
    parser.add_argument("--workdir", type=Path,
                        help="folder for the data (npz), opty's IPOPT log and result "
                             "(default: pinid-peers-<nodes> in the system's temporary folder)")
    parser.add_argument("--cold", action="store_true",
                        help="compile pinid's node derivatives afresh (an empty compile cache "
                             "in the work folder) instead of reusing the on-disk cache")
    parser.add_argument("--json", type=Path, help="also write the results here")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.nodes < 3:
        parser.error(f"--nodes: {args.nodes} is fewer than 3")
    if args.repeat < 1:
        parser.error(f"--repeat: {args.repeat} is fewer than 1")
    if not args.duration > 0:
        parser.error(f"--duration: {args.duration} s is not positive")
    options = {**IPOPT_OPTIONS, "hessian_approximation": args.hessian}
    for option in args.ipopt_option:
        name, equals, value = option.partition("=")
        if not (name and equals and value):
            parser.error(f"--ipopt-option: {option!r} is not NAME=VALUE")
        options[name] = _option_value(value)
    if args.expand:
        options["expand"] = True
    opty = data_check = None
    body = Park2004Body()
    folder = args.workdir or Path(tempfile.gettempdir()) / f"pinid-peers-{args.nodes}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        parser.error(f"--workdir: {folder} cannot be created ({error.strerror})")
    if args.cold:
        cache = Path(tempfile.mkdtemp(prefix="compile-cache-", dir=folder))
        os.environ["BACKENDS_CACHE_DIR"] = str(cache)
    if args.pinid_only:
        data = simulate_data(args.nodes, args.duration, args.seed, body)
        data.save(folder / "park2004_data.npz")
    else:
        examples = args.opty_examples
        if examples is None or not (examples / "model_park2004.py").is_file():
            parser.error("--opty-examples: give the folder holding opty 1.5's "
                         "model_park2004.py and JasonYeadonMeas.txt")
        problem = opty_problem(args.opty_python)
        if problem:
            parser.error(f"--opty-python: {problem}; see this bench's set-up, or run "
                         "--pinid-only")
        opty, data_path = run_opty(args.opty_python, examples.resolve(), args.nodes,
                                   args.duration, args.seed, folder, args.repeat)
        body = Park2004Body.from_values(opty["body"])
        data = Park2004Data.load(data_path)
        mine = simulate_data(args.nodes, args.duration, args.seed, body)
        data_check = float(np.abs(mine.x - data.x).max())
    pinid = identify(data, body, options, args.repeat)
    print(f"data, opty's IPOPT log and result in {folder}")
    print_table(args.nodes, args.duration, args.seed, pinid, opty, data_check)
    if args.json:
        try:
            args.json.write_text(json.dumps({"pinid": pinid, "opty": opty,
                                             "data_check": data_check}, indent=1))
        except OSError as error:
            print(f"peers: --json: {args.json} cannot be written ({error.strerror})",
                  file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
