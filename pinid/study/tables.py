"""The paper's tables from a study's results: Tables 2–5 (section 3, S4), the recovery of the
true gains (beyond the paper) and the S5 cross-check over periods with one-way ANOVA.

Each function returns a pandas DataFrame of numbers (NaN where the paper writes N/A);
:func:`markdown` formats one for the report.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd

from .results import StudyResults
from .spec import GAIN_NAMES

NOT_AVAILABLE = "N/A"


def _speed_label(speed: float) -> str:
    return f"{speed:.1f} m/s"


def paper_layout(results: StudyResults, column: str, period: int = 1) -> pd.DataFrame:
    """``column`` of the trial summaries as the paper lays its tables out: a row per speed, a
    column per participant (the study's order); NaN where the trial has no value."""
    participants = list(dict.fromkeys(t.participant for t in results.study.trials))
    speeds = sorted({t.speed_mps for t in results.study.trials})
    table = pd.DataFrame(np.nan, index=[_speed_label(s) for s in speeds], columns=participants)
    table.index.name = "speed"
    trials = results.trials
    for _, row in trials[trials["period"] == period].iterrows():
        value = row.get(column)
        if value is not None and not (isinstance(value, float) and math.isnan(value)):
            table.loc[_speed_label(row["speed_mps"]), row["participant"]] = float(value)
    return table


def table2_best_r2(results: StudyResults) -> pd.DataFrame:
    """Table 2: the best start's R² of the six leg joint angles per trial."""
    return paper_layout(results, "best_r2")


def table3_similar_best(results: StudyResults) -> pd.DataFrame:
    """Table 3: the number of similar-best starts per trial (N/A where none converged)."""
    table = paper_layout(results, "similar_best")
    return table.where(table > 0)


def table45_std_percent(results: StudyResults, gain: str) -> pd.DataFrame:
    """Tables 4 (P1) and 5 (P2): the gain's standard deviation among the similar best, in
    percent of their mean (N/A for fewer than two)."""
    return paper_layout(results, f"std_pct_{gain}")


def recovery_table(results: StudyResults, period: int = 1) -> pd.DataFrame:
    """Identified (best start) against true gains with the linearised standard errors, one
    row per trial and gain where the truth is known. ``on_bound``: "lower" or "upper" for a
    gain that ended on that bound, whose standard error (meaningless there) is left out."""
    rows = []
    trials = results.trials
    for _, row in trials[trials["period"] == period].iterrows():
        truth = results.truth(row["trial_id"])
        if not truth or pd.isna(row.get("best_key")):
            continue
        for gain in GAIN_NAMES:
            value, error = float(row[gain]), row[f"SE_{gain}"]
            bound = row.get(f"bound_{gain}")
            bound = bound if isinstance(bound, str) else ""
            error = (float(error) if not bound and error is not None and not pd.isna(error)
                     else math.nan)
            rows.append({"trial_id": row["trial_id"], "gain": gain, "truth": truth[gain],
                         "identified": value, "standard_error": error, "on_bound": bound,
                         "error_pct": 100 * (value - truth[gain]) / abs(truth[gain]),
                         "error_in_se": (value - truth[gain]) / error if error > 0
                         else math.nan})
    return pd.DataFrame(rows, columns=["trial_id", "gain", "truth", "identified",
                                       "standard_error", "on_bound", "error_pct",
                                       "error_in_se"])


def period_gains(results: StudyResults) -> pd.DataFrame:
    """S5: the similar best's mean P1 and P2 of every trial on every period."""
    trials = results.trials
    rows = []
    for trial_id, group in trials.groupby("trial_id", sort=False):
        row = {"trial_id": trial_id, "participant": group["participant"].iloc[0],
               "speed_mps": group["speed_mps"].iloc[0]}
        for _, period in group.iterrows():
            for gain in ("P1", "P2"):
                value = period.get(f"mean_similar_{gain}")
                row[f"{gain}_period{period['period']}"] = (
                    math.nan if value is None or pd.isna(value) else float(value))
        rows.append(row)
    return pd.DataFrame(rows)


def _anova(groups: dict[str, list[float]]) -> tuple[float, float, str]:
    """(F, p, note) of scipy's one-way ANOVA; NaN with the reason where it cannot be run."""
    from scipy.stats import f_oneway

    groups = {k: [v for v in values if not math.isnan(v)] for k, values in groups.items()}
    if len(groups) < 2 or any(len(v) < 1 for v in groups.values()):
        return math.nan, math.nan, "fewer than two groups with values"
    if sum(len(v) for v in groups.values()) <= len(groups):
        return math.nan, math.nan, "no degrees of freedom within the groups"
    if all(np.ptp(v) == 0 for v in groups.values()):
        return math.nan, math.nan, "no variation within the groups"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = f_oneway(*groups.values())
    return float(result.statistic), float(result.pvalue), ""


def anova_table(results: StudyResults) -> pd.DataFrame:
    """S5: one-way ANOVA of P1 and P2 across the periods (every trial's value on each
    period) and across the speeds (period 1's values grouped by speed)."""
    gains = period_gains(results)
    periods = range(1, len(results.study.periods) + 1)
    rows = []
    for gain in ("P1", "P2"):
        tests = {}
        if len(results.study.periods) > 1:
            tests["period"] = {f"period {p}": gains[f"{gain}_period{p}"].tolist()
                               for p in periods if f"{gain}_period{p}" in gains}
        if f"{gain}_period1" in gains:
            tests["speed"] = {_speed_label(s): group[f"{gain}_period1"].tolist()
                              for s, group in gains.groupby("speed_mps")}
        for factor, groups in tests.items():
            statistic, p_value, note = _anova(groups)
            rows.append({"gain": gain, "factor": factor, "groups": len(groups),
                         "values": sum(int(np.sum(~np.isnan(v))) for v in groups.values()),
                         "F": statistic, "p": p_value,
                         "group_means": "; ".join(f"{k} {np.nanmean(v):.3f}" if
                                                  np.any(~np.isnan(v)) else f"{k} N/A"
                                                  for k, v in groups.items()),
                         "note": note})
    return pd.DataFrame(rows, columns=["gain", "factor", "groups", "values", "F", "p",
                                       "group_means", "note"])


def _cell(value, digits: int, suffix: str = "") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return NOT_AVAILABLE
    if isinstance(value, float | np.floating):
        return f"{value:.{digits}f}{suffix}"
    return str(value)


def markdown(table: pd.DataFrame, digits: int = 3, suffix: str = "",
             index: bool = True) -> str:
    """A GitHub Markdown table; NaN cells read N/A, numbers ``digits`` decimals + ``suffix``."""
    header = ([table.index.name or ""] if index else []) + [str(c) for c in table.columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for label, row in table.iterrows():
        cells = ([str(label)] if index else []) + [_cell(v, digits, suffix) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
