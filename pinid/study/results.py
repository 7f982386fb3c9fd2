"""A finished (or partly finished) study read back from its results folder as tables.

``starts``: one row per start of the study's plan (status ``missing`` if it never ran, ``error``
if its task raised). ``trials``: one row per trial and period with the paper's statistics —
the best start (lowest tracking RMS among converged starts), the similar best (converged, RMS
within 5 % of the best; gait paper S4), their count, mean gains and the gains' standard
deviation in percent of the mean. ``bound_<gain>`` is "lower" or "upper" for a gain on that
bound (its ``SE_<gain>`` then empty), found from the gains and the study's bounds for starts
stored without the flags.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import pipeline
from .spec import GAIN_NAMES, Study, load_study
from .store import ResultStore

SIMILAR_BEST_TOLERANCE = 0.05
"""Similar best: converged starts whose RMS is within 5 % of the best start's (gait paper S4)."""


@dataclass
class StudyResults:
    """A study's plan and results (see the module docstring)."""

    study: Study
    plan: dict[str, Any]
    store: ResultStore

    @cached_property
    def starts(self) -> pd.DataFrame:
        rows = []
        for task in self.plan["starts"]:
            spec = next(t for t in self.study.trials if t.trial_id == task["trial_id"])
            row: dict[str, Any] = {
                "trial_id": task["trial_id"], "participant": spec.participant,
                "sex": self._sex(spec.participant), "speed_mps": spec.speed_mps,
                "period": task["period_index"] + 1, "start": task["start_index"] + 1,
                "seed": task["seed"], "key": task["key"]}
            if self.store.has("starts", task["key"]):
                data = self.store.read("starts", task["key"])
                row |= {"status": data["status"], "rms_deg": data["rms_deg"], "r2": data["r2"],
                        "objective": data["objective"], "iterations": data["iterations"],
                        "wall_time_s": data["wall_time_s"], "message": data["message"],
                        "cpu_time_s": data.get("cpu_time_s"),
                        "peak_memory_mb": data.get("peak_memory_mb")}
                row |= {g: data["gains"].get(g) for g in GAIN_NAMES}
                flags = data.get("gains_on_bound")
                if flags is None:  # stored before the flags
                    flags = pipeline.gains_on_bound(data["gains"], self.gain_bounds)
                errors = data.get("gain_standard_errors") or {}
                row |= {f"SE_{g}": None if g in flags else errors.get(g) for g in GAIN_NAMES}
                row |= {f"bound_{g}": flags.get(g) for g in GAIN_NAMES}
            else:
                failure = self.store.failure(task["key"])
                row |= {"status": "error" if failure else "missing",
                        "message": f"{failure['error_type']}: {failure['error']}"
                        if failure else "not run"}
            rows.append(row)
        numeric = ["rms_deg", "r2", "objective", "iterations", "wall_time_s", "cpu_time_s",
                   *GAIN_NAMES, *(f"SE_{g}" for g in GAIN_NAMES), "peak_memory_mb"]
        columns = ["trial_id", "participant", "sex", "speed_mps", "period", "start", "seed",
                   "status", *numeric, *(f"bound_{g}" for g in GAIN_NAMES), "message", "key"]
        frame = pd.DataFrame(rows).reindex(columns=columns)
        frame[numeric] = frame[numeric].apply(pd.to_numeric, errors="coerce")
        return frame

    @cached_property
    def gain_bounds(self) -> dict[str, tuple[float, float]]:
        """The bounds of each gain the study's identification used."""
        return {**pipeline.default_gain_bounds(), **self.study.gain_bounds}

    def _sex(self, participant: str) -> str:
        spec = self.study.participants.get(participant)
        return spec.sex if spec else "unspecified"

    @cached_property
    def trials(self) -> pd.DataFrame:
        rows = [_trial_row(group) for _, group in
                self.starts.groupby(["trial_id", "period"], sort=False)]
        return pd.DataFrame(rows)

    def truth(self, trial_id: str) -> dict[str, float] | None:
        spec = next(t for t in self.study.trials if t.trial_id == trial_id)
        if spec.gains is not None:
            return dict(spec.gains)
        trial = self.trial(trial_id)
        gains = (trial.truth or {}).get("gains")
        return dict(gains) if gains else None

    def trial(self, trial_id: str):
        """The trial's data (a pinid Trial) from the results folder."""
        return self.store.read_trial(self.plan["trials"][trial_id]["key"])

    def has_trial(self, trial_id: str) -> bool:
        return self.store.has("trials", self.plan["trials"][trial_id]["key"])

    def start_result(self, key: str) -> dict[str, Any]:
        """A start's whole result (with the identified motion ``q``)."""
        return self.store.read("starts", key)


def _trial_row(group: pd.DataFrame) -> dict[str, Any]:
    first = group.iloc[0]
    row: dict[str, Any] = {k: first[k] for k in ("trial_id", "participant", "sex",
                                                  "speed_mps", "period")}
    converged = group[group["status"] == "converged"]
    row |= {"starts": len(group), "converged": len(converged),
            "errors": int((group["status"] == "error").sum()),
            "missing": int((group["status"] == "missing").sum())}
    if converged.empty:
        return row | {"best_key": None, "similar_best": 0}
    best = converged.loc[converged["rms_deg"].idxmin()]
    similar = converged[converged["rms_deg"] <= best["rms_deg"] * (1 + SIMILAR_BEST_TOLERANCE)]
    row |= {"best_key": best["key"], "best_r2": best["r2"], "best_rms_deg": best["rms_deg"],
            "similar_best": len(similar)}
    row |= {g: best[g] for g in GAIN_NAMES}
    row |= {f"SE_{g}": best[f"SE_{g}"] for g in GAIN_NAMES}
    row |= {f"bound_{g}": best[f"bound_{g}"] for g in GAIN_NAMES}
    for gain in GAIN_NAMES:
        values = similar[gain].to_numpy(float)
        row[f"mean_similar_{gain}"] = float(values.mean())
        row[f"std_pct_{gain}"] = (float(100 * np.std(values, ddof=1) / abs(values.mean()))
                                  if len(values) >= 2 else None)
    return row


def load_results(out_dir: str | Path) -> StudyResults:
    """Read the study and the results under ``out_dir`` (the --out folder of the run)."""
    store = ResultStore(out_dir)
    plan = store.read_plan()
    return StudyResults(load_study(store.root / "study.toml"), plan, store)
