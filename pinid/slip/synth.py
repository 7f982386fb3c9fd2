"""Synthetic SLIP walkers whose true step-to-step controller is known.

No public per-step data of the paper exists, so each synthetic subject is built like this:

* a leg length and mass drawn like the paper's subjects (0.928 ± 0.053 m, 69 ± 12 kg);
* a periodic SLIP gait z* = (Q*, U*) near Table 1: inputs k ~ 28.32 ± ``k_spread``,
  alpha ~ 1.245 ± ``alpha_spread`` and forward speed xdot ~ 0.321 ± ``xdot_spread`` (these gaits
  are in general unstable with fixed inputs, like the Table-1 means);
* a *human energy regulation* outside the SLIP: at every VLO, right after the state is measured,
  an impulsive horizontal push changes the energy by ``gamma (E* - E) + eta``
  (eta ~ N(0, ``sigma_energy``²)). The conservative SLIP cannot change its energy with k and alpha,
  so without this the energy of a noisy walker would random-walk. It also makes the "human"
  differ from the SLIP, as in the paper (one-step SLIP simulations from measured states are
  biased);
* a true linear controller ΔU⁺ = K [ΔQ⁻; ΔU⁻] + eps_u (eps_u ~ N(0, diag(``sigma_u``²))), designed
  by discrete LQR on the extended state z = (Q, U) of the linearised walker (push included) with a
  cost on the input change U⁺ - U⁻ (humans keep their inputs from step to step, so K has
  non-zero U⁻ columns). It stabilises the gait; its K is the ground truth.

Each subject walks ``n_steps`` steps from z*; a (rare) fall restarts the walk at z* and the pair
that crosses the fall is dropped. 10 % of the pairs (random) are held out for evaluation.
Truth saved per subject: z*, K, J = A_full + B K (the linearised closed loop of the walker, push
included), the SLIP-only A, B at z*, and the closed-loop eigenvalues.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.linalg import solve_discrete_are

from ..errors import PinidError
from ..io.atomic import atomic_target
from ..io.paths import check_input_file, check_output_file
from .datafile import ARRAYS, check_arrays, check_meta
from .errors import NoGaitError, SlipInputError
from .gait import PeriodicGait, fixed_point, jacobians
from .model import energy, step

TABLE1_MEAN = np.array([0.321, 0.973, 0.027, 28.32, 1.245])
TABLE1_STD = np.array([0.030, 0.077, 0.011, 8.45, 0.104])
FORMAT_VERSION = 1


@dataclass
class SynthConfig:
    """Parameters of a synthetic study (defaults: the paper's 12 subjects × ~600 steps)."""

    subjects: int = 12
    steps: int = 600
    seed: int = 1
    test_fraction: float = 0.10
    leg_length: tuple[float, float] = (0.928, 0.053)  # m, mean and sd
    mass: tuple[float, float] = (69.0, 12.0)  # kg
    k_spread: float = 3.0
    alpha_spread: float = 0.02
    xdot_spread: float = 0.015
    gamma: float = 0.5
    sigma_energy: float = 0.004
    sigma_ydot: float = 0.006
    sigma_u: tuple[float, float] = (0.05, 0.003)
    max_restarts: int = 1
    max_open_loop_radius: float = 1.45
    g: float = 9.81

    def validate(self):
        def chk(name, ok, expected):
            if not ok:
                raise SlipInputError(name, expected, getattr(self, name))

        chk("seed", isinstance(self.seed, int) and 0 <= self.seed < 2**32,
            "an integer in [0, 2**32)")
        chk("subjects", isinstance(self.subjects, int) and 1 <= self.subjects <= 1000,
            "an integer in [1, 1000]")
        chk("steps", isinstance(self.steps, int) and 30 <= self.steps <= 100000,
            "an integer in [30, 100000]")
        chk("test_fraction", 0.0 < self.test_fraction < 0.5, "in (0, 0.5)")
        chk("gamma", 0.0 < self.gamma <= 1.0, "in (0, 1]")
        chk("sigma_energy", 0.0 <= self.sigma_energy < 0.05, "in [0, 0.05)")
        chk("sigma_ydot", 0.0 <= self.sigma_ydot < 0.05, "in [0, 0.05)")
        chk("sigma_u", len(self.sigma_u) == 2 and all(0 <= s < 10 for s in self.sigma_u),
            "two numbers in [0, 10)")
        for name in ("k_spread", "alpha_spread", "xdot_spread"):
            chk(name, 0.0 <= getattr(self, name) < 20, "in [0, 20)")


@dataclass
class Subject:
    """One synthetic walker and its ground truth (normalised units)."""

    index: int
    l0: float
    mass: float
    gait: PeriodicGait
    K: np.ndarray  # (2, 5) true controller
    J: np.ndarray  # (3, 5) linearised closed loop of the walker (push included)
    A_full: np.ndarray  # (3, 5) walker (push + SLIP) with U+ held
    A: np.ndarray  # (3, 5) SLIP-only
    B: np.ndarray  # (3, 2) SLIP-only
    gamma: float
    closed_loop_radius: float
    info: dict = field(default_factory=dict)

    @property
    def z_star(self) -> np.ndarray:
        return self.gait.z


def push(Q, k, E_star, gamma, eta=0.0, zeta=0.0):
    """Energy regulation at VLO: vertical velocity changes by ``zeta`` and the forward velocity
    so that the energy moves by gamma (E* - E) + eta. Returns None if no forward velocity gives
    that energy (the walker stops)."""
    Q = np.asarray(Q, dtype=float)
    E = float(energy(Q, k))
    E_t = E + gamma * (E_star - E) + eta
    yd = Q[2] + zeta
    v2 = 2.0 * (E_t - Q[1] - 0.5 * k * (1.0 - Q[1]) ** 2) - yd**2
    if not v2 > 0:
        return None
    return np.array([math.sqrt(v2), Q[1], yd])


def walker_step(z, U_plus, E_star, gamma, eta=0.0, zeta=0.0):
    """One step of the synthetic walker: push at VLO, then the SLIP. Returns (Q⁺, fall)."""
    Qp = push(z[:3], z[3], E_star, gamma, eta, zeta)
    if Qp is None:
        return None, "reversal"
    r = step(Qp, z[3], U_plus[0], U_plus[1])
    return (r.Q, None) if r.ok else (None, r.fall)


def _walker_jacobian(z, E_star, gamma, h=1e-5):
    A = np.zeros((3, 5))
    for j in range(4):
        d = np.zeros(5)
        d[j] = h
        qp, f1 = walker_step(z + d, z[3:], E_star, gamma)
        qm, f2 = walker_step(z - d, z[3:], E_star, gamma)
        if qp is None or qm is None:
            raise NoGaitError(f"walker fell while differencing ({f1 or f2})")
        A[:, j] = (qp - qm) / (2 * h)
    return A


def design_controller(A_full, B, rng=None, *, state_scale=None, input_scale=None,
                      alpha_star=None, margin_scale=0.004):
    """Discrete LQR on the extended state z = (Q, U), input U⁺, with a cost on U⁺ - U⁻ and,
    if ``alpha_star`` is given, on the change of the touchdown margin y - sin(alpha⁺)
    (≈ Δy - cos(alpha*) Δalpha⁺): a walker whose touchdown height does not follow its hip height
    soon finds its swing foot below the ground at VLO.

    Returns K (2 × 5) such that ΔU⁺ = K Δz stabilises z⁺ = [A_full + B K; K] z.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    sq = np.array([0.01, 0.01, 0.01, 3.0, 0.02]) if state_scale is None else state_scale
    su = np.array([3.0, 0.02]) if input_scale is None else input_scale
    f = np.exp(rng.uniform(-0.5, 0.5, size=5))  # subject-specific preferences
    Qc = np.diag(f / sq**2)
    R = np.diag(np.exp(rng.uniform(-0.5, 0.5, size=2)) / su**2)
    Rd = np.diag(np.exp(rng.uniform(0.0, 1.5, size=2)) / su**2)  # input-change cost
    Aa = np.zeros((5, 5))
    Aa[:3] = A_full
    Ba = np.zeros((5, 2))
    Ba[:3] = B
    Ba[3:] = np.eye(2)
    S = np.zeros((2, 5))
    S[:, 3:] = np.eye(2)
    Qz = Qc + S.T @ Rd @ S
    Ru = R + Rd
    N = -S.T @ Rd
    if alpha_star is not None:
        c = math.cos(alpha_star)
        w = 1.0 / margin_scale**2
        Qz[1, 1] += w
        Ru[1, 1] += w * c * c
        N[1, 1] += -w * c
    P = solve_discrete_are(Aa, Ba, Qz, Ru, s=N)
    K = -np.linalg.solve(Ru + Ba.T @ P @ Ba, Ba.T @ P @ Aa + N.T)
    return K


def closed_loop(A_full, B, K):
    M = np.zeros((5, 5))
    M[:3] = A_full + B @ K
    M[3:] = K
    return M


def make_subject(index: int, cfg: SynthConfig, rng: np.random.Generator, tries: int = 50):
    """Draw one subject with an existing periodic gait and a stabilising controller."""
    for _ in range(tries):
        l0 = float(np.clip(rng.normal(*cfg.leg_length), 0.75, 1.1))
        mass = float(np.clip(rng.normal(*cfg.mass), 40.0, 120.0))
        k = float(TABLE1_MEAN[3] + cfg.k_spread * rng.standard_normal())
        a = float(TABLE1_MEAN[4] + cfg.alpha_spread * rng.standard_normal())
        xd = float(TABLE1_MEAN[0] + cfg.xdot_spread * rng.standard_normal())
        try:
            g = fixed_point(k, a, xdot=xd, guess=[xd, 0.975, 0.0])
        except (NoGaitError, SlipInputError):
            continue
        if not (0.9 < g.Q[1] < 0.995) or g.spectral_radius > cfg.max_open_loop_radius:
            continue
        try:
            A, B = jacobians(g.z)
            Af = _walker_jacobian(g.z, g.E, cfg.gamma)
            K = design_controller(Af, B, rng, alpha_star=a)
        except (NoGaitError, np.linalg.LinAlgError, ValueError):
            continue
        M = closed_loop(Af, B, K)
        rad = float(np.max(np.abs(np.linalg.eigvals(M))))
        if not rad < 0.9:
            continue
        return Subject(
            index=index,
            l0=l0,
            mass=mass,
            gait=g,
            K=K,
            J=Af + B @ K,
            A_full=Af,
            A=A,
            B=B,
            gamma=cfg.gamma,
            closed_loop_radius=rad,
            info={"open_loop_radius": g.spectral_radius},
        )
    raise NoGaitError(f"could not draw subject {index} with a periodic, stabilisable gait")


def simulate_subject(subj: Subject, cfg: SynthConfig, rng: np.random.Generator, *,
                     n_steps: int | None = None, stop_after_falls: int | None = None):
    """Walk ``n_steps`` (default ``cfg.steps``) steps with the true controller.

    Returns (rows, info): rows are [z⁻ (5), z⁺ (5), eta, zeta] per pair; info counts the falls
    (each restarts the walk at z*). Stops early after ``stop_after_falls`` falls."""
    n_steps = cfg.steps if n_steps is None else n_steps
    zs = subj.z_star
    E_star = subj.gait.E
    su = np.asarray(cfg.sigma_u, dtype=float)
    z = zs.copy()
    rows = []
    restarts = 0
    falls = []
    n = 0
    guard = 0
    while n < n_steps:
        guard += 1
        if guard > 3 * n_steps:
            raise NoGaitError(f"subject {subj.index}: too many falls while synthesising")
        Up = zs[3:] + subj.K @ (z - zs) + su * rng.standard_normal(2)
        Up[1] = float(np.clip(Up[1], 0.05, math.pi / 2 - 0.05))
        Up[0] = max(float(Up[0]), 1.0)
        eta = cfg.sigma_energy * rng.standard_normal()
        zeta = cfg.sigma_ydot * rng.standard_normal()
        Qn, fall = walker_step(z, Up, E_star, subj.gamma, eta, zeta)
        if Qn is None:
            falls.append(fall)
            restarts += 1
            z = zs.copy()
            if stop_after_falls is not None and restarts >= stop_after_falls:
                break
            continue
        zn = np.concatenate([Qn, Up])
        rows.append(np.concatenate([z, zn, [eta, zeta]]))
        z = zn
        n += 1
    arr = np.array(rows).reshape(-1, 12)
    return arr, {"restarts": restarts, "falls": falls}


def _subject_job(args):
    index, cfg, seed_seq = args
    rng = np.random.default_rng(seed_seq)
    redraws = 0
    while True:
        subj = make_subject(index, cfg, rng)
        # a trial walk of 150 steps first: fragile walkers (falls) are redrawn, because
        # dropping the steps that fall biases the data (selection on the noise)
        _, info = simulate_subject(subj, cfg, rng, n_steps=150, stop_after_falls=1)
        if info["restarts"] == 0:
            arr, info = simulate_subject(subj, cfg, rng, stop_after_falls=cfg.max_restarts + 1)
            if info["restarts"] <= cfg.max_restarts:
                break
        redraws += 1
        if redraws > 40:
            raise NoGaitError(f"subject {index}: no robust walker in 40 draws")
    subj.info.update(info)
    subj.info["redraws"] = redraws
    n = arr.shape[0]
    n_test = max(1, int(round(cfg.test_fraction * n)))
    test = np.zeros(n, dtype=bool)
    test[rng.choice(n, size=n_test, replace=False)] = True
    return subj, arr, test


@dataclass
class SynthData:
    """A synthetic (or loaded) study: step pairs of all subjects plus truth."""

    subject: np.ndarray  # (n,) int
    z_minus: np.ndarray  # (n, 5)
    z_plus: np.ndarray  # (n, 5)
    test: np.ndarray  # (n,) bool
    l0: np.ndarray  # (S,)
    mass: np.ndarray  # (S,)
    truth: dict  # arrays over subjects: z_star, K, J, A, B, A_full, closed_loop_radius, ...
    meta: dict

    @property
    def n_subjects(self) -> int:
        return int(self.l0.shape[0])

    def subject_data(self, s: int, split: str = "train"):
        """(Q⁻, U⁻, Q⁺, U⁺) of subject ``s`` for split 'train', 'test' or 'all'."""
        m = self.subject == s
        if split == "train":
            m &= ~self.test
        elif split == "test":
            m &= self.test
        elif split != "all":
            raise SlipInputError("split", "'train', 'test' or 'all'", split)
        zm, zp = self.z_minus[m], self.z_plus[m]
        return zm[:, :3], zm[:, 3:], zp[:, :3], zp[:, 3:]

    def save(self, path) -> Path:
        path = check_output_file(path, "path")
        arrays = {
            "subject": self.subject,
            "z_minus": self.z_minus,
            "z_plus": self.z_plus,
            "test": self.test,
            "l0": self.l0,
            "mass": self.mass,
            "meta_json": np.array(json.dumps(self.meta)),
        }
        for k, v in self.truth.items():
            arrays["truth_" + k] = np.asarray(v)
        _atomic_savez(path, arrays)
        return path

    @classmethod
    def load(cls, path) -> SynthData:
        """Read and check a file written by :meth:`save` (``slip synth``).

        Every array must have its documented dtype and shape and finite values; subject
        indices are integers naming existing subjects, each with at least
        :data:`~pinid.slip.datafile.MIN_TRAIN_PAIRS` training and one held-out pair; leg lengths
        and masses are plausible; ``meta_json`` is a JSON object of this format
        (:mod:`pinid.slip.datafile`). Raises :class:`SlipInputError` naming the array otherwise.
        """
        try:
            path = check_input_file(path, "data file")
        except PinidError as error:
            raise SlipInputError("data file", "an existing .npz written by `slip synth`",
                                 str(error).split(": ", 1)[1]) from None
        try:
            with np.load(path, allow_pickle=False) as f:
                d = {k: f[k] for k in f.files}
        except Exception as e:  # noqa: BLE001 - any unreadable file is an input error
            raise SlipInputError("data file", "a readable .npz written by `slip synth`",
                                 f"{path}: {type(e).__name__}") from None
        missing = [k for k in ARRAYS if k not in d]
        if missing:
            raise SlipInputError("data file", f"arrays {', '.join(ARRAYS)}",
                                 f"{path} is missing {', '.join(missing)}")
        check_arrays(d)
        truth = {k[6:]: d[k] for k in d if k.startswith("truth_")}
        return cls(
            subject=d["subject"].astype(int),
            z_minus=d["z_minus"].astype(float),
            z_plus=d["z_plus"].astype(float),
            test=d["test"].astype(bool),
            l0=d["l0"].astype(float),
            mass=d["mass"].astype(float),
            truth=truth,
            meta=check_meta(d["meta_json"]),
        )


def _atomic_savez(path: Path, arrays: dict):
    with atomic_target(path, suffix=".npz") as temporary:
        np.savez_compressed(temporary, **arrays)


def synthesize(cfg: SynthConfig | None = None, *, progress: bool = False,
               workers: int | None = None) -> SynthData:
    """Build ``cfg.subjects`` synthetic walkers and walk them. Subjects run in parallel
    processes (``workers``, default: number of CPUs, capped at the subjects)."""
    cfg = SynthConfig() if cfg is None else cfg
    cfg.validate()
    seeds = np.random.SeedSequence(cfg.seed).spawn(cfg.subjects)
    jobs = [(i, cfg, seeds[i]) for i in range(cfg.subjects)]
    workers = min(cfg.subjects, os.cpu_count() or 1) if workers is None else workers
    results = _run_jobs(_subject_job, jobs, workers, progress, "synth subjects")
    subj_l, rows, tests, subs = [], [], [], []
    for s, arr, test in results:
        subj_l.append(s)
        rows.append(arr)
        tests.append(test)
        subs.append(np.full(arr.shape[0], s.index))
    arr = np.concatenate(rows)
    truth = {
        "z_star": np.array([s.z_star for s in subj_l]),
        "K": np.array([s.K for s in subj_l]),
        "J": np.array([s.J for s in subj_l]),
        "A_full": np.array([s.A_full for s in subj_l]),
        "A": np.array([s.A for s in subj_l]),
        "B": np.array([s.B for s in subj_l]),
        "E_star": np.array([s.gait.E for s in subj_l]),
        "closed_loop_radius": np.array([s.closed_loop_radius for s in subj_l]),
        "open_loop_radius": np.array([s.info["open_loop_radius"] for s in subj_l]),
        "restarts": np.array([s.info["restarts"] for s in subj_l]),
        "redraws": np.array([s.info["redraws"] for s in subj_l]),
        "energy_noise": arr[:, 10],
        "ydot_noise": arr[:, 11],
    }
    meta = {
        "format": "pinid.slip.synth",
        "version": FORMAT_VERSION,
        "units": "normalised (l0 = m = g = 1); l0 in m, mass in kg",
        "state_names": ["xdot", "y", "ydot"],
        "input_names": ["k", "alpha"],
        "config": asdict(cfg),
    }
    return SynthData(
        subject=np.concatenate(subs),
        z_minus=arr[:, :5],
        z_plus=arr[:, 5:10],
        test=np.concatenate(tests),
        l0=np.array([s.l0 for s in subj_l]),
        mass=np.array([s.mass for s in subj_l]),
        truth=truth,
        meta=meta,
    )


def _run_jobs(fn, jobs, workers, progress, desc):
    from tqdm import tqdm

    if workers <= 1 or len(jobs) <= 1:
        it = map(fn, jobs)
        return list(tqdm(it, total=len(jobs), desc=desc, disable=not progress))
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    with ctx.Pool(workers) as pool:
        it = pool.imap(fn, jobs)
        return list(tqdm(it, total=len(jobs), desc=desc, disable=not progress))
