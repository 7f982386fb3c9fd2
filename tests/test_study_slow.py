"""The smoke study end to end: F1 and M3 at 0.8 and 1.2 m/s × 2 starts, 2-s trials with the S5
periods (so 6-s synthetic trials), through ``pinid study run`` and ``pinid study report``; a
SIGKILL and a resume; a separately started Dask scheduler and worker: 4 trials × 3 periods × 2
starts = 24 starts.

M3 stands in for M5 (docs/benchmarks.md says why): a smoke study checks the machinery, not a
body whose synthesis is hard.

CI time is shared: one module-scoped uninterrupted run synthesizes the trials and solves every
start; the kill and cluster tests copy its trials and every start but F1's four period-1
starts into their folders (results are keyed by content, so they are found as finished) and
compute those four again, which must equal the reference run's. The smoke identification
starts within ±15 % of the truths without the staged homotopy, at most 150 iterations, so each
start is a single short solve: it checks the machinery, not recovery.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import pinid

pytestmark = pytest.mark.slow
distributed = pytest.importorskip("distributed")

PINID_HOME = str(Path(pinid.__file__).resolve().parents[1])
"""Where the pinid under test lives (the installed copy, or a source tree that holds the built
bridge): the CLI, the scheduler and the worker import the same one."""
STARTS = 24
"""Starts in the smoke study (4 trials × 3 periods × 2 starts); 4 of them are F1's on
period 1 (:func:`recomputed`)."""
ENV = {**os.environ, "PYTHONPATH": PINID_HOME}
PINID = [sys.executable, "-P", "-m", "pinid.cli"]
REPORT_FILES = ["index.md", "starts.csv", "table2_best_r2.csv", "table2_best_r2.md",
                "table3_similar_best.csv", "table4_std_P1.csv", "table5_std_P2.csv",
                "recovery.csv", "fig2_joint_angles.png", "fig3_gains_vs_speed.png",
                "fig3_gains.csv", "fig4_stick_plot.png", "fig4_swing_path.csv",
                "fig5_swing_path_orders.png", "fig5_swing_orders.csv", "s5_period_gains.csv",
                "s5_anova.csv", "s5_anova.md", "s5_periods.png"]
VOLATILE = {"wall_time_s", "cpu_time_s", "peak_memory_mb"}


def pinid(*args, check=True, **kwargs):
    result = subprocess.run([*PINID, *map(str, args)], env=ENV, capture_output=True,
                            text=True, **kwargs)
    if check and result.returncode != 0:
        raise AssertionError(f"pinid {' '.join(map(str, args))}: {result.returncode}\n"
                             f"{result.stdout}\n{result.stderr[-3000:]}")
    return result


def smoke_study(path: Path) -> Path:
    pinid("study", "init", "--participants", "F1", "M3", "--speeds", "0.8", "1.2",
          "--duration", "2", "--starts", "2", "-o", path)
    data = tomllib.loads(path.read_text())
    truths = [t["gains"] for t in data["trials"]]
    data["synthesis"]["periodic_gait"] = "direct"
    data["solver"]["options"] = {"max_iter": 150}
    data["identification"] |= {"homotopy": False, "gain_bounds": {
        n: [0.85 * min(g[n] for g in truths), 1.15 * max(g[n] for g in truths)]
        for n in truths[0]}}
    path.write_text(tomli_w.dumps(data))
    return path


def plan(folder: Path) -> dict:
    return json.loads((folder / "plan.json").read_text())


def starts_on_disk(folder: Path) -> dict[str, Path]:
    return {p.stem: p for p in (folder / "starts").glob("*.json")}


def recomputed(start: dict) -> bool:
    """The starts the kill and cluster tests compute again: F1's on period 1."""
    return start["period_index"] == 0 and start["trial_id"].startswith("F1")


def seed_from(reference: Path, folder: Path) -> int:
    """Copy the reference run's periodic gaits, trials and every start but the
    :func:`recomputed` ones into ``folder``; returns the number of starts copied."""
    for kind in ("periodic", "trials"):
        shutil.copytree(reference / kind, folder / kind)
    (folder / "starts").mkdir()
    copied = 0
    for start in plan(reference)["starts"]:
        if not recomputed(start):
            shutil.copy2(reference / "starts" / f"{start['key']}.json", folder / "starts")
            copied += 1
    return copied


def assert_same_results(folder: Path, reference: Path) -> None:
    keys = [s["key"] for s in plan(reference)["starts"]]
    assert [s["key"] for s in plan(folder)["starts"]] == keys
    assert set(starts_on_disk(folder)) == set(keys)
    for key in keys:
        got, want = (json.loads((f / "starts" / f"{key}.json").read_text())
                     for f in (folder, reference))
        assert {k: v for k, v in got.items() if k not in VOLATILE | {"q", "gains"}} == \
            {k: v for k, v in want.items() if k not in VOLATILE | {"q", "gains"}}
        for gain, value in want["gains"].items():
            assert got["gains"][gain] == pytest.approx(value, rel=1e-9, abs=1e-12)
        if want["q"] is not None:
            np.testing.assert_allclose(got["q"], want["q"], rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted smoke run on a LocalCluster and its report."""
    folder = tmp_path_factory.mktemp("smoke")
    study = smoke_study(folder / "smoke.toml")
    started = time.perf_counter()
    run = pinid("study", "run", study, "--out", folder / "results", "--workers", "1",
                "--quiet", check=False)
    seconds = time.perf_counter() - started
    report = pinid("study", "report", folder / "results", "-o", folder / "report")
    return {"folder": folder, "study": study, "results": folder / "results", "run": run,
            "report": report, "seconds": seconds}


def test_the_smoke_study_runs_and_reports_every_table_and_figure(reference):
    run, results = reference["run"], reference["results"]
    assert run.returncode == 0, run.stdout + run.stderr[-3000:]
    assert (f"{STARTS} in the study, 0 already finished, {STARTS} computed, 0 failed; 4 trials"
            in run.stdout)
    assert len(starts_on_disk(results)) == STARTS
    report = reference["folder"] / "report"
    for name in REPORT_FILES:
        assert (report / name).is_file() and (report / name).stat().st_size > 0, name
    index = (report / "index.md").read_text()
    assert all(name in index for name in REPORT_FILES if name != "index.md")
    starts = [json.loads(p.read_text()) for p in starts_on_disk(results).values()]
    converged = [s for s in starts if s["status"] == "converged"]
    assert converged, "no smoke start converged"
    import pandas as pd

    table2 = pd.read_csv(report / "table2_best_r2.csv", index_col=0)
    for trial_id in {s["trial_id"] for s in converged if s["period_index"] == 0}:
        participant, speed = trial_id.split("_")
        best = min((s for s in converged if s["trial_id"] == trial_id
                    and s["period_index"] == 0), key=lambda s: s["rms_deg"])
        assert table2.loc[f"{float(speed):.1f} m/s", participant] == pytest.approx(best["r2"])
    anova = pd.read_csv(report / "s5_anova.csv")
    assert set(anova["factor"]) == {"period", "speed"} and set(anova["gain"]) == {"P1", "P2"}


def test_a_killed_run_resumes_without_recomputing_and_ends_as_the_uninterrupted_run(
        reference, tmp_path):
    folder = tmp_path / "results"
    copied = seed_from(reference["results"], folder)
    (tmp_path / "tmp").mkdir()  # a SIGKILL leaves the task's temporary URDF folder behind
    process = subprocess.Popen([*PINID, "study", "run", str(reference["study"]), "--out",
                                str(folder), "--workers", "1", "--quiet"],
                               env=ENV | {"TMPDIR": str(tmp_path / "tmp")},
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + 900
        while len(starts_on_disk(folder)) == copied and process.poll() is None:
            assert time.monotonic() < deadline, "no start finished in 15 minutes"
            time.sleep(0.2)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the CLI and its Dask workers at once
        process.wait()
    before = {k: (p.stat().st_ino, p.stat().st_mtime_ns) for k, p in
              starts_on_disk(folder).items()}
    assert copied < len(before) < STARTS, "the kill came too late to interrupt anything"
    rerun = pinid("study", "run", reference["study"], "--out", folder, "--workers", "1",
                  "--quiet")
    assert (f"{STARTS} in the study, {len(before)} already finished, "
            f"{STARTS - len(before)} computed, "
            "0 failed; 0 trials") in rerun.stdout
    after = starts_on_disk(folder)
    assert all((after[k].stat().st_ino, after[k].stat().st_mtime_ns) == v
               for k, v in before.items())  # nothing finished was written again
    assert not list(folder.rglob(".*.tmp"))  # no half-written file
    assert_same_results(folder, reference["results"])


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_a_separate_scheduler_and_worker_give_the_same_results_and_record_a_raising_start(
        reference, tmp_path):
    folder = tmp_path / "results"
    seed_from(reference["results"], folder)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port",
                                  str(port), "--no-dashboard"], env=ENV,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                 start_new_session=True)
    worker = subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "1",
                               "--no-dashboard"], env=ENV, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    failing = next(s for s in plan(reference["results"])["starts"] if recomputed(s))
    try:
        with distributed.Client(address, timeout="60s") as client:
            client.wait_for_workers(1, timeout=120)

            def install_fault(seed):  # runs in the worker: that start of period 1 raises
                import pinid.study.pipeline as pipeline

                pipeline.fault_seed = seed  # read at call time (workers cache task functions)
                if not hasattr(pipeline, "real_solve_start"):
                    real = pipeline.real_solve_start = pipeline.solve_start

                    def solve_start(study, trial, period, start_seed):
                        if start_seed == pipeline.fault_seed and period.end_s == 2:
                            raise RuntimeError("injected failure")
                        return real(study, trial, period, start_seed)

                    pipeline.solve_start = solve_start

            def remove_fault():
                import pinid.study.pipeline as pipeline

                pipeline.fault_seed = None

            client.run(install_fault, failing["seed"])
            first = pinid("study", "run", reference["study"], "--out", folder, "--scheduler",
                          address, "--quiet", check=False)
            assert first.returncode == 1, first.stdout + first.stderr[-2000:]
            assert f"{STARTS - 4} already finished, 3 computed, 1 failed" in first.stdout
            record = json.loads((folder / "failures" / f"{failing['key']}.json").read_text())
            assert record["error_type"] == "RuntimeError"
            assert record["error"] == "injected failure" and record["seed"] == failing["seed"]
            client.run(remove_fault)
            second = pinid("study", "run", reference["study"], "--out", folder,
                           "--scheduler", address, "--quiet")
            assert f"{STARTS - 1} already finished, 1 computed, 0 failed" in second.stdout
    finally:
        for process in (worker, scheduler):
            os.killpg(process.pid, signal.SIGTERM)
        for process in (worker, scheduler):
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
    assert not (folder / "failures" / f"{failing['key']}.json").exists()
    assert_same_results(folder, reference["results"])
