"""The study's memory check before its cluster starts: the per-task peak model against the
measured peaks, and the refusal, resize and pass-through of ``run_study`` / ``pinid study run``
with the available memory set by the test (no cluster, no solve)."""

from __future__ import annotations

import contextlib

import pytest
from _study_data import fabricated_trial

from pinid.cli import main
from pinid.errors import InputError
from pinid.study import memory, pipeline, runner, study_from_dict, table1_study, write_study
from pinid.study.plan import make_plan

MEASURED_PEAK_MB = {
    "synthesis": {201: 330.5, 501: 524.3, 1001: 865.7, 1501: 1214.5},
    "start": {201: 315.1, 501: 445.3, 1001: 1006.8},
    "periodic gait": {50: 999.5},
}
"""Peak resident set (MB) by nodes of each task in a fresh process, measured by
``python bench/memory.py --synth-durations 4 10 20 30 --start-durations 4 10 20``."""


@pytest.mark.parametrize("kind", ["synthesis", "start"])
def test_the_model_grows_with_the_nodes_and_bounds_the_measured_peaks(kind):
    predictions = [memory.peak_mb(kind, nodes) for nodes in (101, 501, 1001, 1501, 3001)]
    assert all(b > a for a, b in zip(predictions, predictions[1:], strict=False))
    assert MEASURED_PEAK_MB[kind]
    for nodes, measured in MEASURED_PEAK_MB[kind].items():
        predicted = memory.peak_mb(kind, nodes)
        assert measured <= predicted <= (1 + memory.MODEL_TOLERANCE) * measured


def test_the_periodic_gait_bound_holds_its_measured_peak():
    (measured,) = MEASURED_PEAK_MB["periodic gait"].values()
    assert measured <= memory.PERIODIC_PEAK_MB <= (1 + memory.MODEL_TOLERANCE) * measured


def periods_study(starts: int = 1):
    """F1 at 1.2 m/s with the S5 periods: 30-s synthesis, starts on 10-, 20- and 10-s periods."""
    return table1_study(participants=["F1"], speeds_mps=[1.2], duration_s=10.0, starts=starts)


def test_the_largest_task_is_the_synthesis_until_the_trial_is_stored():
    plan = make_plan(periods_study())
    rate = pipeline.synthetic_nodes_per_second()
    largest = memory.largest_task(plan, plan.starts)
    candidates = {"synthesis": memory.peak_mb("synthesis", 30 * rate + 1),
                  "start": memory.peak_mb("start", 20 * rate + 1),
                  "periodic gait": memory.PERIODIC_PEAK_MB}
    assert largest.kind == max(candidates, key=candidates.get)
    assert largest.peak_mb == pytest.approx(max(candidates.values()))
    after = memory.largest_task(plan, plan.starts, synthesized=["F1_1.2"])
    assert (after.kind, after.nodes, after.duration_s) == ("start", 20 * rate + 1, 20.0)
    assert after.peak_mb == pytest.approx(memory.peak_mb("start", 20 * rate + 1))
    only_first = [s for s in plan.starts if s.period_index == 0]
    assert memory.largest_task(plan, only_first, ["F1_1.2"]).nodes == 10 * rate + 1
    assert memory.largest_task(plan, []) is None


def test_a_trial_file_is_sized_by_its_samples_in_the_period(tmp_path):
    pipeline.save_trial(fabricated_trial("F1", duration_s=12.0), tmp_path / "walk.json")
    study = study_from_dict({
        "participants": {},
        "trials": [{"participant": "F1", "speed_mps": 1.2, "file": "walk.json"}],
        "periods": [{"start_s": 1.0, "end_s": 5.0}, {"start_s": 2.0, "end_s": 11.0}]},
        tmp_path)
    plan = make_plan(study)
    largest = memory.largest_task(plan, plan.starts)
    assert (largest.kind, largest.nodes) == ("start", 9 * 50 + 1)  # the file's 50 Hz


def test_workers_that_fit_are_kept_fewer_are_resized_none_is_refused():
    plan = make_plan(periods_study())
    peak = memory.largest_task(plan, plan.starts).peak_mb
    usable = memory.MEMORY_FRACTION
    workers, notice = memory.fit_workers(plan, plan.starts, 2, available_mb=2 * peak / usable)
    assert (workers, notice) == (2, None)
    workers, notice = memory.fit_workers(plan, plan.starts, 4,
                                         available_mb=2.5 * peak / usable)
    assert workers == 2
    assert notice.startswith(f"4 workers would need 4 × {peak / 1024:.1f} GB (")
    assert notice.endswith("running 2 workers") and "\n" not in notice
    with pytest.raises(InputError, match=r"^memory: one worker would need .* GB for .* "
                       r"available \(80% usable\); the study's longest period is \[0, 20\] s"):
        memory.fit_workers(plan, plan.starts, 1, available_mb=0.9 * peak / usable)


class FakeCluster:
    """Records what ``run_study`` asked of the local cluster; runs nothing."""

    def __init__(self, monkeypatch):
        self.calls = []
        monkeypatch.setattr(runner, "dask_client", self.client)
        monkeypatch.setattr(runner, "_run", lambda *args: None)

    @contextlib.contextmanager
    def client(self, workers, scheduler, memory_limit):
        self.calls.append((workers, scheduler, memory_limit))
        yield object()


def test_run_study_resizes_its_cluster_before_it_starts_and_says_so(tmp_path, monkeypatch):
    study = periods_study()
    peak = memory.largest_task(make_plan(study), make_plan(study).starts).peak_mb
    available = 1.5 * peak / memory.MEMORY_FRACTION
    monkeypatch.setattr(memory, "available_memory_mb", lambda: available)
    cluster, said = FakeCluster(monkeypatch), []
    runner.run_study(study, tmp_path / "resized", workers=2, progress=False, say=said.append)
    assert cluster.calls == [(1, None, int(available * 2**20))]
    assert len(said) == 1 and said[0].endswith("; running 1 worker")
    runner.run_study(study, tmp_path / "fits", workers=1, progress=False, say=said.append)
    assert cluster.calls[-1] == (1, None, int(available * 2**20)) and len(said) == 1
    # an external scheduler's workers are not this machine's: nothing is checked
    monkeypatch.setattr(memory, "available_memory_mb", lambda: 1.0)
    runner.run_study(study, tmp_path / "remote", scheduler="tcp://127.0.0.1:8786",
                     progress=False, say=said.append)
    assert cluster.calls[-1] == (None, "tcp://127.0.0.1:8786", "auto") and len(said) == 1


def test_pinid_study_run_refuses_a_study_too_large_for_the_memory(tmp_path, monkeypatch,
                                                                  capsys):
    path = write_study(periods_study(), tmp_path / "study.toml")
    monkeypatch.setattr(memory, "available_memory_mb", lambda: 512.0)
    cluster = FakeCluster(monkeypatch)
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--workers",
                 "2", "--quiet"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1
    assert error.startswith("pinid: error: memory: one worker would need ")
    assert "0.5 GB available" in error and "longest period is [0, 20] s" in error
    assert cluster.calls == []


def test_pinid_study_run_prints_the_resize_in_one_line(tmp_path, monkeypatch, capsys):
    study = periods_study()
    path = write_study(study, tmp_path / "study.toml")
    peak = memory.largest_task(make_plan(study), make_plan(study).starts).peak_mb
    monkeypatch.setattr(memory, "available_memory_mb",
                        lambda: 1.2 * peak / memory.MEMORY_FRACTION)
    cluster = FakeCluster(monkeypatch)
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out"), "--workers",
                 "3", "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("pinid study run: 3 workers would need 3 × ")
    assert lines[0].endswith("; running 1 worker")
    assert cluster.calls[0][0] == 1
