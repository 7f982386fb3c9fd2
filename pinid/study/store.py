"""A study's results on disk, one JSON file per finished task, named by its key.

Layout of DIR::

    study.toml             the study as last run (trial files as absolute paths)
    plan.json              the keys of every task of that study (what the report reads)
    periodic/KEY.json      periodic gaits
    trials/KEY.json        trials (pinid trial files)
    starts/KEY.json        identification starts (summary, identified motion)
    failures/KEY.json      tasks that raised or whose worker died, with the error

Every file is written atomically (a temporary name in the same folder, then a rename), so a
crash leaves either the whole result or none. A failure file is removed when the task later
succeeds.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from . import pipeline

KINDS: tuple[str, ...] = ("periodic", "trials", "starts", "failures")


class ResultStore:
    """Read and write a study's result files under ``root``."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def path(self, kind: str, key: str) -> Path:
        if kind not in KINDS:
            raise ValueError(f"unknown kind {kind!r}")
        return self.root / kind / f"{key}.json"

    def has(self, kind: str, key: str) -> bool:
        return self.path(kind, key).is_file()

    def read(self, kind: str, key: str) -> dict[str, Any]:
        return json.loads(self.path(kind, key).read_text(encoding="utf-8"))

    def write(self, kind: str, key: str, data: dict[str, Any]) -> Path:
        path = pipeline.write_text_atomic(self.path(kind, key),
                                          json.dumps(data, separators=(",", ":")))
        if kind != "failures":
            self.path("failures", key).unlink(missing_ok=True)
        return path

    def write_trial(self, key: str, trial) -> Path:
        path = pipeline.save_trial(trial, self.path("trials", key))
        self.path("failures", key).unlink(missing_ok=True)
        return path

    def read_trial(self, key: str):
        return pipeline.load_trial(self.path("trials", key))

    def record_failure(self, key: str, task: str, error: BaseException,
                       context: dict[str, Any]) -> Path:
        data = {"key": key, "task": task, "error_type": type(error).__name__,
                "error": str(error) or repr(error), **context}
        return self.write("failures", key, data)

    def failure(self, key: str) -> dict[str, Any] | None:
        return self.read("failures", key) if self.has("failures", key) else None

    def write_plan(self, plan_data: dict[str, Any], study_text: str) -> None:
        pipeline.write_text_atomic(self.root / "study.toml", study_text)
        pipeline.write_text_atomic(self.root / "plan.json", json.dumps(plan_data, indent=1))

    def read_plan(self) -> dict[str, Any]:
        path = self.root / "plan.json"
        if not path.is_file():
            from pinid.errors import InputError

            raise InputError("DIR", f"{self.root} holds no study results (no plan.json)",
                             "the --out folder of pinid study run")
        return json.loads(path.read_text(encoding="utf-8"))
