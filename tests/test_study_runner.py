"""The study runner's machinery on an in-process Dask cluster with stand-in tasks: caching by
content key, recomputing only what a change affects, failures recorded with their error."""

from __future__ import annotations

import dataclasses
import json
import os
import threading

import numpy as np
import pytest
from _study_data import fabricated_trial

from pinid.study import pipeline, table1_study
from pinid.study.plan import make_plan
from pinid.study.runner import run_study

distributed = pytest.importorskip("distributed")


class StandIns:
    """Cheap stand-ins for the periodic gait, synthesis and start tasks that count calls.

    Dask pickles the task functions even in-process, so they are module functions reading
    this object through a module global (``ACTIVE``), not bound methods.
    """

    def __init__(self, failing_seed=None, error=None):
        self.calls = {"periodic": [], "synthesize": [], "start": []}
        self.failing_seed = failing_seed
        self.error = error or RuntimeError("solver exploded")
        self.broken_trial = None


ACTIVE = StandIns()
LOCK = threading.Lock()


def fake_periodic_gait(spec, speed_mps, method):
    with LOCK:
        ACTIVE.calls["periodic"].append((spec.name, speed_mps))
    return {"speed": speed_mps}


def fake_synthesize(study, trial, periodic):
    assert periodic == {"speed": trial.speed_mps}
    if trial.trial_id == ACTIVE.broken_trial:
        raise ValueError("closed loop did not converge")
    with LOCK:
        ACTIVE.calls["synthesize"].append(trial.trial_id)
    return fabricated_trial(trial.participant, study.duration_s, trial.speed_mps,
                            seed=trial.seed)


def fake_solve_start(study, trial, period, seed):
    with LOCK:
        ACTIVE.calls["start"].append((trial.name, period.start_s, period.end_s, seed))
    if seed == ACTIVE.failing_seed:
        raise ACTIVE.error
    gains = {"P1": 0.5 + (seed % 1000) / 2000, "P2": 0.8, "Kp_hip": 1000.0,
             "Kd_hip": 150.0, "Kp_knee": 800.0, "Kd_knee": 120.0}
    return {"seed": seed, "status": "converged", "objective": 1.0, "gains": gains,
            "initial_gains": gains, "rms_deg": 1.0 + (seed % 7) / 100, "r2": 0.99,
            "iterations": 10, "wall_time_s": 0.1, "message": "stand-in",
            "gain_standard_errors": {}, "time_s": [0.0], "q": None}


@pytest.fixture()
def client():
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as made:
        yield made


def small_study(**changes):
    study = table1_study(participants=["F1", "M5"], speeds_mps=[0.8, 1.2], duration_s=2.0,
                         starts=2)
    return dataclasses.replace(study, **changes)


def use(monkeypatch, stand_ins: StandIns) -> StandIns:
    global ACTIVE
    ACTIVE = stand_ins
    monkeypatch.setattr(pipeline, "periodic_gait", fake_periodic_gait)
    monkeypatch.setattr(pipeline, "synthesize", fake_synthesize)
    monkeypatch.setattr(pipeline, "solve_start", fake_solve_start)
    return stand_ins


def test_a_rerun_computes_nothing_and_reads_every_result_back(tmp_path, client, monkeypatch):
    fake = use(monkeypatch, StandIns())
    study = small_study()
    first = run_study(study, tmp_path, client=client, progress=False)
    assert (first.total, first.cached, first.computed, first.failed) == (24, 0, 24, 0)
    assert len(fake.calls["periodic"]) == 4 and len(fake.calls["synthesize"]) == 4
    plan = make_plan(study)
    for start in plan.starts:
        saved = json.loads((tmp_path / "starts" / f"{start.key}.json").read_text())
        assert saved["seed"] == start.seed and saved["trial_id"] == start.trial_id
    second = run_study(study, tmp_path, client=client, progress=False)
    assert (second.cached, second.computed) == (24, 0)
    assert len(fake.calls["start"]) == 24 and len(fake.calls["synthesize"]) == 4


def test_a_changed_setting_recomputes_only_what_it_affects(tmp_path, client, monkeypatch):
    fake = use(monkeypatch, StandIns())
    run_study(small_study(), tmp_path, client=client, progress=False)
    more = run_study(small_study(starts=3), tmp_path, client=client, progress=False)
    assert (more.cached, more.computed) == (24, 12)  # one more start per trial and period
    assert len(fake.calls["synthesize"]) == 4  # the trials were found on disk
    changed = run_study(small_study(starts=3, identification={"homotopy": False}), tmp_path,
                        client=client, progress=False)
    assert (changed.cached, changed.computed) == (0, 36)
    assert len(fake.calls["synthesize"]) == 4 and len(fake.calls["periodic"]) == 4
    study = small_study()
    trials = list(study.trials)
    trials[0] = dataclasses.replace(trials[0], gains=trials[0].gains | {"P1": 0.6})
    truth = run_study(dataclasses.replace(study, trials=tuple(trials)), tmp_path,
                      client=client, progress=False)
    assert (truth.cached, truth.computed) == (18, 6)  # that trial's 3 periods × 2 starts
    assert len(fake.calls["synthesize"]) == 5 and len(fake.calls["periodic"]) == 4


def test_a_start_that_raises_is_recorded_and_the_others_finish(tmp_path, client, monkeypatch):
    study = small_study()
    failing = make_plan(study).starts[5]
    use(monkeypatch, StandIns(failing_seed=failing.seed))
    summary = run_study(study, tmp_path, client=client, progress=False)
    seeds = [s.seed for s in make_plan(study).starts]
    failed = seeds.count(failing.seed)  # the same seed starts every period of that trial
    assert summary.failed == failed and summary.computed == 24 - failed
    record = json.loads((tmp_path / "failures" / f"{failing.key}.json").read_text())
    assert record["error_type"] == "RuntimeError" and record["error"] == "solver exploded"
    assert record["trial_id"] == failing.trial_id and record["seed"] == failing.seed
    assert not (tmp_path / "starts" / f"{failing.key}.json").exists()
    fixed = use(monkeypatch, StandIns())
    again = run_study(study, tmp_path, client=client, progress=False)
    assert (again.computed, again.failed) == (failed, 0)  # only the failed ones are retried
    assert len(fixed.calls["start"]) == failed
    assert not (tmp_path / "failures" / f"{failing.key}.json").exists()


def dying_solve_start(study, trial, period, seed):
    if str(seed) == os.environ.get("PINID_TEST_DYING_SEED"):
        os._exit(1)  # the worker process dies, as under the OOM killer
    return fake_solve_start(study, trial, period, seed)


def test_a_killed_worker_is_recorded_with_its_error(tmp_path, monkeypatch):
    import dask

    study = small_study(starts=1, periods=small_study().periods[:1])
    dying = make_plan(study).starts[1]
    # Worker processes import this module afresh (multiprocessing passes sys.path on) and
    # inherit the environment: the seed that kills its worker travels that way.
    monkeypatch.setenv("PINID_TEST_DYING_SEED", str(dying.seed))
    use(monkeypatch, StandIns())
    monkeypatch.setattr(pipeline, "solve_start", dying_solve_start)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                     dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        summary = run_study(study, tmp_path, client=client, progress=False)
    # Tasks queued on the dying worker may be lost with it; the rest finish.
    assert summary.failed >= 1 and summary.computed + summary.failed == 4
    assert all(f["error_type"] in ("KilledWorker", "LostTask") for f in summary.failures), \
        summary.failures
    record = json.loads((tmp_path / "failures" / f"{dying.key}.json").read_text())
    assert record["error_type"] == "KilledWorker" and dying.key in record["error"]


def test_a_failed_trial_fails_its_starts_and_says_so(tmp_path, client, monkeypatch):
    fake = use(monkeypatch, StandIns())
    fake.broken_trial = "M5_0.8"
    summary = run_study(small_study(), tmp_path, client=client, progress=False)
    assert summary.failed == 6 and summary.computed == 18
    assert all(f["trial_id"] == "M5_0.8" and f["cause"] == "its trial failed"
               for f in summary.failures)
    assert np.all([f["error"] == "closed loop did not converge" for f in summary.failures])
