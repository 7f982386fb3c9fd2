"""Run a study on Dask distributed, resumably.

Periodic gaits, synthetic trials and identification starts are Dask tasks: each trial depends
on its participant's periodic gait at that speed, each start on its trial. The client alone
writes results (atomically, by content key; :mod:`pinid.study.store`), so workers need no
shared file system and a crash, a kill or a Ctrl-C loses only the tasks in flight: the next run
finds every finished result by its key and submits only the rest. A task that raises, or whose
worker dies (``KilledWorker``), is recorded in ``failures/`` with its error and retried by the
next run; the rest of the study goes on. A task Dask cancels instead (queued on a worker that
died) has no exception of its own and is recorded as :class:`LostTask`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pinid.errors import InputError

from . import memory, pipeline
from .plan import Plan, StartTask, make_plan
from .spec import Study
from .store import ResultStore
from .writing import study_toml


@dataclass
class RunSummary:
    """What one run did: starts in the study, found finished, computed, failed."""

    total: int
    cached: int
    computed: int = 0
    failed: int = 0
    failures: list[dict[str, Any]] = field(default_factory=list)
    trials_computed: int = 0

    @property
    def complete(self) -> bool:
        return self.cached + self.computed == self.total

    def line(self) -> str:
        return (f"starts: {self.total} in the study, {self.cached} already finished, "
                f"{self.computed} computed, {self.failed} failed; "
                f"{self.trials_computed} trials synthesized")


def worker_count(workers: int | None) -> int:
    """``workers``, or one per core; :class:`InputError` outside 1 to 256."""
    count = workers or os.cpu_count() or 1
    if not 1 <= count <= 256:
        raise InputError("workers", f"{count} is out of range", "1 to 256")
    return count


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None,
                memory_limit: int | str = "auto") -> Iterator[Any]:
    """A Dask client: of a LocalCluster of ``workers`` single-thread processes (default: one
    per core) with ``memory_limit`` each (bytes; "auto": Dask's equal share of the machine's
    memory), or of the cluster whose scheduler listens at ``scheduler`` (tcp://HOST:PORT)."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as error:
            raise InputError("scheduler", f"cannot reach {scheduler} ({error})",
                             "the address of a running dask scheduler") from None
        with client:
            yield client
        return
    count = worker_count(workers)
    with LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                      memory_limit=memory_limit, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


def run_study(study: Study, out_dir: str | Path, workers: int | None = None,
              scheduler: str | None = None, client=None, progress: bool = True,
              say: Callable[[str], None] = print) -> RunSummary:
    """Run every start of ``study`` not yet finished under ``out_dir``; see the module doc.

    ``client``: an existing ``distributed.Client`` (else one is made from ``workers`` or
    ``scheduler``, see :func:`dask_client`). A local cluster gets only as many workers as the
    predicted peak memory of the largest pending task allows (:mod:`pinid.study.memory`; the
    change is passed to ``say`` in one line), and a study that does not fit on one worker is
    refused with an :class:`InputError` before anything starts.
    """
    plan = make_plan(study)
    store = ResultStore(out_dir)
    store.write_plan(plan.to_dict(), study_toml(study))
    todo = [s for s in plan.starts if not store.has("starts", s.key)]
    summary = RunSummary(total=len(plan.starts), cached=len(plan.starts) - len(todo))
    if not todo:
        return summary
    if client is not None:
        _run(client, plan, store, todo, summary, progress)
        return summary
    limit: int | str = "auto"
    if scheduler is None:
        synthesized = [i for i, task in plan.trials.items() if store.has("trials", task.key)]
        available = memory.available_memory_mb()
        workers, notice = memory.fit_workers(plan, todo, worker_count(workers), synthesized,
                                             available)
        if notice:
            say(notice)
        limit = memory.worker_memory_limit(available, workers)
    with dask_client(workers, scheduler, limit) as made:
        _run(made, plan, store, todo, summary, progress)
    return summary


def _trial_sources(client, plan: Plan, store: ResultStore, trial_ids) -> dict[str, Any]:
    """A future or scattered value of every trial the pending starts need, and the tasks
    that make them: {"trial:ID": …, key of each submitted task: (kind, key, context)}."""
    study = plan.study
    sources: dict[str, Any] = {}
    submitted: dict[str, tuple] = {}
    periodic_futures: dict[str, Any] = {}
    for trial_id in trial_ids:
        task, spec = plan.trials[trial_id], plan.trial_spec(trial_id)
        if store.has("trials", task.key):
            sources[trial_id] = client.scatter(store.read_trial(task.key), hash=False)
            continue
        if not spec.synthetic:  # read on the client: workers need not see the file
            trial = pipeline.load_trial(spec.file)
            store.write_trial(task.key, trial)
            sources[trial_id] = client.scatter(trial, hash=False)
            continue
        periodic_key = task.periodic_key
        if store.has("periodic", periodic_key):
            periodic = store.read("periodic", periodic_key)
        elif periodic_key in periodic_futures:
            periodic = periodic_futures[periodic_key]
        else:
            periodic = client.submit(pipeline.periodic_gait, study.participants[spec.participant],
                                     spec.speed_mps, study.periodic_gait,
                                     key=f"periodic-{periodic_key}", pure=False)
            periodic_futures[periodic_key] = periodic
            submitted[periodic.key] = ("periodic", periodic_key, {"trial_id": trial_id})
        future = client.submit(pipeline.synthesize, study, spec, periodic,
                               key=f"trial-{task.key}", pure=False, priority=1)
        submitted[future.key] = ("trials", task.key, {"trial_id": trial_id})
        sources[trial_id] = future
    return {"sources": sources, "submitted": submitted,
            "futures": list(periodic_futures.values())
            + [f for f in sources.values() if hasattr(f, "key") and f.key in submitted]}


def _run(client, plan: Plan, store: ResultStore, todo: list[StartTask], summary: RunSummary,
         progress: bool) -> None:
    from distributed import as_completed

    study = plan.study
    made = _trial_sources(client, plan, store, dict.fromkeys(s.trial_id for s in todo))
    sources, submitted = made["sources"], made["submitted"]
    futures = list(made["futures"])
    for start in todo:
        future = client.submit(pipeline.solve_start, study, sources[start.trial_id],
                               study.periods[start.period_index], start.seed,
                               key=f"start-{start.key}", pure=False)
        submitted[future.key] = ("starts", start.key, {
            "trial_id": start.trial_id, "period_index": start.period_index,
            "start_index": start.start_index, "seed": start.seed})
        futures.append(future)
    bar = _progress_bar(summary, progress)
    failed_trials: set[str] = set()
    try:
        for future in as_completed(futures):
            kind, key, context = submitted[future.key]
            _record(future, kind, key, context, store, summary, failed_trials)
            future.release()
            if kind == "starts":
                bar.update()
                bar.set_postfix_str(f"failed {summary.failed}")
    finally:
        bar.close()


def _record(future, kind: str, key: str, context: dict, store: ResultStore,
            summary: RunSummary, failed_trials: set[str]) -> None:
    """Write a finished task's result, or its failure, under the store."""
    if future.status == "finished":
        result = future.result()
        if kind == "trials":
            store.write_trial(key, result)
            summary.trials_computed += 1
        elif kind == "starts":
            store.write("starts", key, result | context)
            summary.computed += 1
        else:
            store.write(kind, key, result)
        return
    task = {"periodic": "periodic gait", "trials": "trial", "starts": "start"}[kind]
    error = future.exception() if future.status == "error" else None
    if error is None:  # cancelled: lost with a worker, or its input was
        error = LostTask(f"the {task} task was {future.status} before it finished "
                         "(its worker or its input was lost); the next run retries it")
    if kind != "starts":  # a periodic gait's or trial's failure fails the trial's starts
        failed_trials.add(context["trial_id"])
    else:
        if context["trial_id"] in failed_trials:
            context = context | {"cause": "its trial failed"}
        summary.failed += 1
        summary.failures.append({"key": key, "error_type": type(error).__name__,
                                 "error": str(error), **context})
    store.record_failure(key, task, error, context)


class LostTask(RuntimeError):
    """A task Dask cancelled rather than failed: no exception of its own to record."""


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(summary: RunSummary, enabled: bool):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    bar = tqdm(total=summary.total, initial=summary.cached, desc="study starts", unit="start",
               smoothing=0.1)
    bar.set_postfix_str("failed 0")
    return bar
