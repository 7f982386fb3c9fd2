"""How many local workers a study's memory allows, decided before the cluster starts.

A worker's resident set peaks in the largest task it runs: the periodic gait, the closed-loop
synthesis of a whole synthetic trial (``synthesis.duration_s`` × 50 + 1 nodes: with the S5
periods, three times the main period), or an identification start on one period (its samples).
The syntheses' and the starts' peaks grow with the nodes; each is predicted by the line
``a + b · nodes`` that lies on or above every peak resident set measured in a fresh process by::

    python bench/memory.py --synth-durations 4 10 20 30 --start-durations 4 10 20

(its "envelope" lines: a start's peak depends also on its iterations, so a least-squares line
would under-predict some).

A study whose workers would together need more than :data:`MEMORY_FRACTION` of the memory
available is run on fewer workers; one that does not fit on one is refused. Nothing is checked
for an external scheduler, whose workers run on machines this one cannot see.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from pinid.errors import InputError

from . import pipeline
from .plan import Plan, StartTask
from .spec import Period

SYNTHESIS_PEAK_MB: tuple[float, float] = (194.0, 0.68)
"""(a MB, b MB per node) of a synthesis's peak resident set (the closed loop over the trial)."""
START_PEAK_MB: tuple[float, float] = (141.4, 0.865)
"""(a MB, b MB per node) of an identification start's peak resident set (informed estimate,
stages and the identification's solve on one period)."""
PERIODIC_PEAK_MB = 1010.0
"""Peak resident set of a periodic gait (one gait cycle; independent of the study's sizes)."""
MODEL_TOLERANCE = 0.3
"""Largest relative over-prediction of a measured peak by its line (the line never lies below
a measured peak)."""
MEMORY_FRACTION = 0.8
"""Share of the available memory the workers' predicted peaks may use together. Each worker's
Dask memory limit is its equal share of the available memory (:func:`worker_memory_limit`),
and Dask pauses a worker whose resident set passes 80 % of its limit; the solvers keep freed
memory for the next factorisation (:mod:`backends.process`), so a worker paused at its peak
might never resume. At 0.8 the predicted peak stays below that threshold; the rest covers the
model's error and the client."""


@dataclass(frozen=True)
class TaskSize:
    """A task's kind ("synthesis", "start", "periodic gait"), its problem's nodes and length
    (s), and its predicted peak resident set (MB)."""

    kind: str
    nodes: int
    duration_s: float
    peak_mb: float
    period: Period | None = None

    def describe(self) -> str:
        if self.kind == "synthesis":
            return f"the {self.duration_s:g}-s synthesis ({self.nodes} nodes)"
        if self.kind == "start":
            period = self.period or Period(0.0, self.duration_s)
            return (f"a start on the period [{period.start_s:g}, {period.end_s:g}] s "
                    f"({self.nodes} nodes)")
        return "the periodic gait"


def peak_mb(kind: str, nodes: int) -> float:
    """Predicted peak resident set (MB) of a ``kind`` task ("synthesis" or "start") whose
    problem has ``nodes`` nodes."""
    a, b = {"synthesis": SYNTHESIS_PEAK_MB, "start": START_PEAK_MB}[kind]
    return a + b * max(int(nodes), 1)


def _window_nodes(time_s, period: Period) -> int:
    """Samples of a trial inside ``period`` (as :func:`pipeline.crop` keeps them)."""
    start, end = (time_s[0] + t for t in (period.start_s, period.end_s))
    return int(((time_s >= start - 1e-9) & (time_s <= end + 1e-9)).sum())


def largest_task(plan: Plan, starts: Iterable[StartTask],
                 synthesized: Iterable[str] = ()) -> TaskSize | None:
    """The pending task of largest predicted peak: the starts ``starts``, with the syntheses
    and periodic gaits of their synthetic trials except those in ``synthesized`` (trial ids
    already in the store). None when nothing is pending."""
    study = plan.study
    done = set(synthesized)
    rate = pipeline.synthetic_nodes_per_second()
    sizes: list[TaskSize] = []
    files: dict[str, object] = {}
    for start in starts:
        spec = plan.trial_spec(start.trial_id)
        period = study.periods[start.period_index]
        if spec.synthetic:
            nodes = int(round(period.duration_s * rate)) + 1
            if start.trial_id not in done:
                total = int(round(study.duration_s * rate)) + 1
                sizes.append(TaskSize("synthesis", total, study.duration_s,
                                      peak_mb("synthesis", total)))
                sizes.append(TaskSize("periodic gait", 0, 0.0, PERIODIC_PEAK_MB))
        else:
            key = str(spec.file)
            if key not in files:
                files[key] = pipeline.load_trial(Path(key)).time_s
            nodes = _window_nodes(files[key], period)
        sizes.append(TaskSize("start", nodes, period.duration_s, peak_mb("start", nodes),
                              period))
    return max(sizes, key=lambda s: s.peak_mb, default=None)


def available_memory_mb() -> float:
    """The memory the machine can give new processes without swapping (MB): psutil's
    ``available``, else ``MemAvailable`` of ``/proc/meminfo``; inf when neither is readable."""
    try:
        import psutil
    except ImportError:
        try:
            for line in Path("/proc/meminfo").read_text().splitlines():
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) / 1024  # kB
        except OSError:
            pass
        return math.inf
    return psutil.virtual_memory().available / 2**20


def worker_memory_limit(available_mb: float, workers: int) -> int | str:
    """Each worker's Dask memory limit (bytes): an equal share of the available memory, so a
    worker that outgrows its share is restarted by its nanny (its task recorded as failed and
    retried by the next run) before the kernel's out-of-memory killer picks a process, which
    may be the client that records the study. ``"auto"`` when the memory is unknown."""
    if not math.isfinite(available_mb):
        return "auto"
    return int(available_mb * 2**20 / workers)


def _gb(mb: float) -> str:
    return f"{mb / 1024:.1f} GB"


def fit_workers(plan: Plan, starts: Iterable[StartTask], requested: int,
                synthesized: Iterable[str] = (), available_mb: float | None = None
                ) -> tuple[int, str | None]:
    """(workers, notice): ``requested`` if their predicted peaks fit in
    :data:`MEMORY_FRACTION` of the available memory, else as many as fit with a one-line
    notice saying so. :class:`InputError` when not even one worker fits."""
    task = largest_task(plan, starts, synthesized)
    available = available_memory_mb() if available_mb is None else float(available_mb)
    if task is None or not math.isfinite(available):
        return requested, None
    usable = MEMORY_FRACTION * available
    fits = int(usable // task.peak_mb) if task.peak_mb > 0 else requested
    if fits >= requested:
        return requested, None
    longest = max(plan.study.periods, key=lambda p: p.duration_s)
    if fits < 1:
        raise InputError(
            "memory", f"one worker would need {_gb(task.peak_mb)} for {task.describe()}, "
            f"{_gb(available)} available ({MEMORY_FRACTION:.0%} usable); the study's longest "
            f"period is [{longest.start_s:g}, {longest.end_s:g}] s",
            "shorter periods or synthesis.duration_s, or a machine with more free memory")
    notice = (f"{requested} workers would need {requested} × {_gb(task.peak_mb)} "
              f"({task.describe()}) of {_gb(available)} available "
              f"({MEMORY_FRACTION:.0%} usable); running {fits} worker{'s' if fits > 1 else ''}")
    return fits, notice
