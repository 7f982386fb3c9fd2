"""Studies: the gait paper's identification study (cohort × speeds × periods × starts) as one
command, on Dask distributed, resumable, with the paper's tables and figures.

>>> from pinid.study import table1_study, write_study, load_study, run_study, write_report
>>> write_study(table1_study(), "study.toml")
>>> run_study(load_study("study.toml"), "results/", workers=2)
>>> write_report("results/", "report/")
"""

from __future__ import annotations

from typing import Any

from .cohort import table1_study
from .spec import Period, Study, TrialSpec, load_study, study_from_dict
from .writing import study_toml, write_study

__all__ = ["Period", "Study", "TrialSpec", "load_study", "run_study", "study_from_dict",
           "study_toml", "table1_study", "write_report", "write_study"]


def __getattr__(name: str) -> Any:
    # The runner imports dask, the report matplotlib and pandas: only when asked for.
    if name == "run_study":
        from .runner import run_study

        return run_study
    if name == "write_report":
        from .report import write_report

        return write_report
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
