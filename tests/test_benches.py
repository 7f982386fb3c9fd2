"""Every bench runs at its smallest size and prints its table.

Each bench of ``bench/`` runs as a subprocess (of the installed pinid, as a user runs it; its
caches in a fresh folder) with the options of :data:`CASES`, and must exit 0 and print the
lines its patterns match: the table's header and a row per thing it measured. The benches on a
synthetic trial share one: the 2-s trial of the reference body ``bench/basins.py`` makes
(:func:`basins_trial`, the periodic gait's solve takes most of its minute). A bench whose
smallest run takes minutes is slow; ``bench/peers.py`` is covered by ``test_bench_peers.py``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
TRIAL = "1.80:75:1.2"
"""The reference body (height m : mass kg : belt speed m/s) of the shared synthetic trial."""
TRIAL_S = 2.0
"""The shortest trial with the three swings the informed start needs (s)."""
NUMBER = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


@dataclass(frozen=True)
class Case:
    """A bench run: its script, options (``{trial}`` and ``{tmp}`` filled in), the patterns
    its output must match (a line each), and whether it needs the shared trial or is slow."""

    bench: str
    args: tuple[str, ...]
    patterns: tuple[str, ...]
    trial: bool = False
    slow: bool = False
    label: str = ""

    @property
    def id(self) -> str:
        return self.label or self.bench


CASES = (
    Case("import_time", ("--repeat", "1"),
         (rf"^import pinid: {NUMBER} s \(median of 1; target < 0\.5 s\)$",
          rf"^process wall time: {NUMBER} s, bare interpreter {NUMBER} s$")),
    Case("dynamics", ("--nodes", "11"),
         (r"^model 'planar_biped': nq=9 nv=9",
          r"^max relative difference to pin\.rnea: (0\.0e\+00|\d\.\de-(1\d|[2-9]\d))$",
          r"^variant\s+us/node\s+ratio to pin\.rnea$",
          rf"^pin\.rnea \(numeric, per call\)\s+{NUMBER}\s+1\.00$",
          rf"^CasADi Function, map\(11\), per node\s+{NUMBER}\s+{NUMBER}$",
          rf"^generated C -O2, map\(11\), per node\s+{NUMBER}\s+{NUMBER}$")),
    Case("nlp_backends", ("--problems", "cartpole", "cartpole-stagewise", "--nodes", "100"),
         (r"^problem\s+N\s+n\s+m\s+backend\s+status\s+iter\s+time\[s\]",
          r"^cartpole\s+100\s+499\s+396\s+ipopt\s+converged\s",
          r"^cartpole\s+100\s+499\s+396\s+sqp-osqp\s+converged\s",
          r"^cartpole-sta\s+100\s+\d+\s+\d+\s+ipopt\s+converged\s",
          r"^cartpole-sta\s+100\s+\d+\s+\d+\s+fatrop\s+converged\s",
          r"^sqp-osqp time split")),
    Case("c3d_files", ("tests/data/walk_cgm_excerpt.c3d",
                       "tests/data/walking5_excerpt.c3d,72,1.8", "--workdir", "{tmp}"),
         (r"^== tests/data/walk_cgm_excerpt\.c3d \(plug_in_gait_markers\.toml\)$",
          r"^walk_cgm_excerpt\.c3d: markers 100 Hz",
          r"^  events vs the EVENT group",
          r"^\s+r heel strike\s+\d\.\d{3} s:\s+[-+]\d",
          r"^  largest \|difference\|: floor \d",
          r"^== tests/data/walking5_excerpt\.c3d \(opensim_walking\.toml\)$",
          r"^walking5_excerpt\.c3d: .*participant 72 kg, 1\.8 m$")),
    Case("c3d_files", ("--identify", "--starts", "1", "tests/data/walking5_excerpt.c3d,72,1.8",
                       "--workdir", "{tmp}"),
         (r"^  identify --gain-bounds paper --starts 1: converged \(.*\), R² 0\.\d{4}, RMS",
          r"^    per joint: r_hip R² 0\.\d{3}, RMS \d+\.\d\d°; r_knee",
          rf"^    gains: P1 {NUMBER}.*; Kd_knee {NUMBER}",
          r"^    result: .*walking5_excerpt_paper_1\.json$"), slow=True,
         label="c3d_files-identify"),
    Case("slip", ("--subjects", "2", "--steps", "50", "--out", "{tmp}"),
         (rf"^synth\s+2 x 50: wall\s+{NUMBER} s",
          r"^identify\s+3 methods \+ evaluation \+ report: wall",
          rf"^K rel\. error linear\s+: max {NUMBER} median {NUMBER}",
          r"^K rel\. error optimized",
          r"^K rel\. error sindy",
          r"^falls \{'linear'")),
    Case("basins", ("--trials", TRIAL, "--duration", "{duration}", "--starts", "1",
                    "--strategies", "truth", "--no-phase-knots"),
         (r"^== trial 1\.80:75:1\.2, 2 s, truth RMS \d\.\d{3}°",
          r"^strategy\s+seed\s+status\s+RMS °",
          r"^truth\s+1\s+converged\s+\d\.\d{3}\s",
          r"^strategy\s+starts\s+truth basin\s+near best\s+trials recovered",
          r"^truth\s+1\s+\d+%\s+\d+%\s+\d/1\s"), trial=True),
    Case("stages", ("--trials", TRIAL, "--duration", "{duration}", "--start", "truth",
                    "--variants", "default"),
         (r"^start: truth; gain change from 'default' in standard errors:",
          r"^== 1\.80:75:1\.2, 2 s, truth RMS \d\.\d{3}°$",
          r"^default\s+converged RMS \d\.\d{4}°\s+\d+ it\s+\d+ s \| \d+ it"), trial=True),
    Case("truth_basin", ("--trials", TRIAL, "--duration", "{duration}"),
         (r"^== 1\.80:75:1\.2, 2 s: truth RMS \d\.\d{3}°, objective at the truth",
          r"^from\s+status\s+it\s+time\s+objective\s+RMS \| gain error %",
          r"^truth motion\s+converged\s",
          r"^staged\s+converged\s",
          r"^staged, raw stage 0\s+converged\s"), trial=True),
    Case("identify", ("--trial", "{trial}", "--configs", "default", "--no-scaling"),
         (r"^reference start: .*, 101 nodes, informed gains, seed 1$",
          r"^default: .*: converged, \d+ iterations",
          r"^  stage\s+iterations\s+wall s\s+build s",
          r"^  open-loop fit\s+\d+", r"^  fixed gains\s+\d+", r"^  identification\s+\d+",
          rf"^  gains: P1 {NUMBER}, P2 {NUMBER}, Kp_hip"), trial=True),
    # slow: minutes at their smallest size
    Case("identify", ("--trial", "{trial}", "--configs", "default", "--sizes", "101", "151",
                      "--iterations", "3"),
         (r"^default: .*: converged",
          r"^ nodes iterations\s+solve s\s+evals s ms/iteration",
          rf"^\s+101\s+3\s+{NUMBER}", rf"^\s+151\s+3\s+{NUMBER}",
          rf"^log-log slope of time per iteration against nodes: {NUMBER}$"),
         trial=True, slow=True, label="identify-scaling"),
    Case("nlp_backends", ("--problems", "gait-id-default", "--nodes", "2", "--backends", "ipopt",
                      "sqp-osqp"),
         (r"^problem\s+N\s+n\s+m\s+backend\s+status",
          r"^gait-id-defa\s+2\s+\d+\s+\d+\s+ipopt\s+converged\s",
          r"^gait-id-defa\s+2\s+\d+\s+\d+\s+sqp-osqp\s+\S+\s+\d+\s",
          r"^options gait-id-default ipopt: \{"), slow=True, label="backends-gait-id-default"),
    Case("nlp_backends", ("--problems", "gait-id", "gait-id-near", "--nodes", "2", "--backends",
                      "ipopt", "sqp-osqp"),
         (r"^gait-id\s+2\s+\d+\s+\d+\s+ipopt\s+converged\s",
          r"^gait-id\s+2\s+\d+\s+\d+\s+sqp-osqp\s+\S+\s+\d+\s",
          r"^gait-id-near\s+2\s+\d+\s+\d+\s+ipopt\s+converged\s",
          r"^gait-id-near\s+2\s+\d+\s+\d+\s+sqp-osqp\s+\S+\s+\d+\s",
          r"^options gait-id-near sqp-osqp: \{"), slow=True, label="backends-gait-id"),
    Case("basins", ("--trials", TRIAL, "--duration", "{duration}", "--starts", "1",
                    "--strategies", "truth"),
         (r"^making basins_1\.80m_75\.0kg_1\.20mps_2s_seed1_phase_knots\.json",
          r"^truth\s+1\s+converged\s+\d\.\d{3}\s",
          r"^truth\s+1\s+\d+%\s+\d+%\s+\d/1\s"), slow=True, label="basins-phase-knots"),
    Case("realism", ("--speeds", "1.2", "--duration", "{duration}"),
         (r"^1\.80 m, 75 kg$",
          r"^feature \(deg\)\s+Winter 1\.325\s+periodic 1\.2\s+synthetic 1\.2$",
          rf"^hip range\s+{NUMBER}\s+{NUMBER}\s+{NUMBER}$",
          rf"^mean belt speed - asked \(m/s\)\s+-\s+-\s+{NUMBER}$",
          r"^periodic 1\.2 m/s: .* IPOPT iterations",
          r"^synthetic 1\.2 m/s: 2 s, \d+ IPOPT iterations"), slow=True),
    Case("synth", ("--duration", "1", "--configs", "default"),
         (rf"^periodic gait: {NUMBER} s$",
          r"^node derivatives, knots at the phase changes \(default\): closed loop .*"
          r"\(converged\); build"), slow=True),
    Case("measured", ("--table", "tests/data/moore2013_unpertpost_5-25s.csv",
                      "--events", "tests/data/moore2013_unpertpost_5-25s_events.csv",
                      "--windows", "5", "--duration", "3", "--configs", "default",
                      "--starts", "1"),
         (r"^window 5 s, default \.\.\.$",
          r"^default\s+5-8 s: R² 0\.\d{4} \(lowest \w+ 0\.\d{4}\), RMS \d+\.\d\d°, converged",
          rf"^    P1 {NUMBER}.*; Kd_knee {NUMBER}"), slow=True),
    Case("out_of_class", ("--kinds", "correlated-noise", "--speeds", "1.2", "--duration",
                          "{duration}", "--starts", "1"),
         (r"^identifying correlated-noise at 1\.2 m/s \(1 starts\) \.\.\.$",
          r"^kind\s+m/s\s+status\s+RMS °\s+truth °\s+R²",
          r"^correlated-noise\s+1\.2\s+converged\s+\d\.\d{3}\s+\d\.\d{3}\s+\d\.\d{4}\s"
          r".*\s(yes|no)"), slow=True),
    Case("memory", ("--synth-durations", "--start-durations", "{duration}"),
         (r"^task\s+s\s+nodes\s+peak MB\s+wall s$",
          rf"^baseline\s+0\s+0\s+{NUMBER}\s+{NUMBER}$",
          rf"^periodic\s+0\s+\d+\s+{NUMBER}\s+{NUMBER}$",
          rf"^start\s+2\s+101\s+{NUMBER}\s+{NUMBER}\s+converged, RMS \d\.\d{{3}}°$"),
         slow=True),
)

ELSEWHERE = {"peers": "tests/test_bench_peers.py"}


def _params() -> list:
    return [pytest.param(case, id=case.id, marks=[pytest.mark.slow] if case.slow else [])
            for case in CASES]


def _env(cache: Path) -> dict[str, str]:
    return {**os.environ, "PINID_BENCH_CACHE": str(cache),
            "MPLBACKEND": "Agg", "PYTHONWARNINGS": "ignore"}


def _run(arguments: list[str], cache: Path, timeout_s: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *arguments], cwd=ROOT, env=_env(cache),
                          capture_output=True, text=True, timeout=timeout_s)


@pytest.fixture(scope="session")
def bench_cache(tmp_path_factory) -> Path:
    """The benches' trial cache (``$PINID_BENCH_CACHE``), shared by this session's runs."""
    return tmp_path_factory.mktemp("bench-cache")


@pytest.fixture(scope="session")
def basins_trial(bench_cache) -> Path:
    """The shared trial, made by ``bench/basins.py``'s own ``make_case`` into the cache."""
    code = ("import sys; sys.path.insert(0, 'bench'); from basins import make_case; "
            f"make_case({TRIAL!r}, {TRIAL_S}, 1)")
    run = _run(["-P", "-c", code], bench_cache, 600)  # -P: the installed pinid, not ./pinid
    assert run.returncode == 0, run.stderr[-3000:]
    made = sorted(bench_cache.glob("basins_*.json"))
    assert len(made) == 1, made
    return made[0]


def missing_patterns(printed: str, patterns: tuple[str, ...]) -> list[str]:
    """The patterns no line of ``printed`` matches."""
    lines = printed.splitlines()
    return [p for p in patterns if not any(re.search(p, line) for line in lines)]


@pytest.mark.parametrize("case", _params())
def test_bench_prints_its_table(case, request, bench_cache, tmp_path):
    trial = request.getfixturevalue("basins_trial") if case.trial else None
    arguments = [a.format(trial=trial, tmp=tmp_path, duration=f"{TRIAL_S:g}")
                 for a in case.args]
    run = _run([str(BENCH / f"{case.bench}.py"), *arguments], bench_cache, 900)
    assert run.returncode == 0, run.stderr[-3000:]
    missing = missing_patterns(run.stdout, case.patterns)
    assert not missing, f"{missing} not in:\n{run.stdout[-3000:]}"


def test_every_bench_is_covered():
    covered = {case.bench for case in CASES} | set(ELSEWHERE)
    assert {path.stem for path in BENCH.glob("*.py")} <= covered


def test_missing_patterns_can_fail():
    printed = "problem N\ncartpole 100 499 396 ipopt failed\n"
    assert missing_patterns(printed, (r"^problem", r"ipopt\s+converged")) == [
        r"ipopt\s+converged"]
