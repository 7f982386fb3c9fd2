"""``pinid study report``: every table (CSV + Markdown) and figure (PNG) of a study, with an
``index.md`` linking them all. Files are written atomically; the CSVs hold the numbers every
figure is drawn from."""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from pinid.errors import InputError

from . import figures, pipeline, tables
from .results import StudyResults, load_results


def _write_csv(table: pd.DataFrame, path: Path, index: bool = True) -> Path:
    return pipeline.write_text_atomic(path, table.to_csv(index=index))


def _save_png(figure, path: Path) -> Path:
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".png")
    os.close(handle)
    try:
        figure.savefig(temporary, dpi=120)
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


class Report:
    """A report being written: each table and figure is saved as it is added (and kept in
    ``tables`` and ``figures`` by name); :meth:`write` writes index.md last."""

    def __init__(self, folder: Path, title: str):
        self.folder, self.lines = folder, [f"# {title}", ""]
        self.tables: dict[str, pd.DataFrame] = {}
        self.figures: dict[str, object] = {}
        self.index_path = folder / "index.md"

    def table(self, name: str, caption: str, table: pd.DataFrame, digits=3, suffix="",
              index=True) -> None:
        self.tables[name] = table
        _write_csv(table, self.folder / f"{name}.csv", index)
        text = f"{caption}\n\n" + tables.markdown(table, digits, suffix, index)
        pipeline.write_text_atomic(self.folder / f"{name}.md", f"# {text}")
        self.lines += [f"## {caption}", "", tables.markdown(table, digits, suffix, index),
                       f"Files: [{name}.csv]({name}.csv), [{name}.md]({name}.md)", ""]

    def figure(self, name: str, caption: str, figure, data: list[str] = ()) -> None:
        self.figures[name] = figure
        _save_png(figure, self.folder / f"{name}.png")
        links = "".join(f", [{d}]({d})" for d in data)
        self.lines += [f"## {caption}", "", f"![{caption}]({name}.png)", "",
                       f"Files: [{name}.png]({name}.png){links}", ""]

    def note(self, text: str) -> None:
        self.lines += [text, ""]

    def write(self) -> Path:
        return pipeline.write_text_atomic(self.index_path, "\n".join(self.lines))


def _figure_trial(results: StudyResults, wanted: str | None) -> pd.Series | None:
    period1 = results.trials[(results.trials["period"] == 1)
                             & results.trials["best_key"].notna()]
    if wanted is not None:
        if wanted not in set(results.trials["trial_id"]):
            raise InputError("trial", f"{wanted!r} is not a trial of the study",
                             ", ".join(results.trials["trial_id"].unique()))
        chosen = period1[period1["trial_id"] == wanted]
        return chosen.iloc[0] if len(chosen) else None
    if period1.empty:
        return None
    ordered = period1.sort_values("best_r2")
    return ordered.iloc[(len(ordered) - 1) // 2]  # the median R²


def _paper_tables(results: StudyResults, index: Report) -> None:
    index.table("table2_best_r2", "Table 2: best R² of the six leg joint angles per trial "
                "(N/A: no start converged)", tables.table2_best_r2(results))
    index.table("table3_similar_best", "Table 3: number of similar-best starts (converged, "
                "RMS within 5 % of the best)", tables.table3_similar_best(results), digits=0)
    for number, gain in ((4, "P1"), (5, "P2")):
        index.table(f"table{number}_std_{gain}", f"Table {number}: std of {gain} among the "
                    "similar best, % of their mean (N/A: fewer than two)",
                    tables.table45_std_percent(results, gain), digits=2, suffix=" %")
    recovery = tables.recovery_table(results)
    if len(recovery):
        index.table("recovery", "Recovery of the true gains (best start of period 1, "
                    "linearised standard errors; on_bound: the gain ended on that bound and "
                    "has none)", recovery, digits=4, index=False)


def _trial_figures(results: StudyResults, index: Report, wanted: str | None) -> None:
    chosen = _figure_trial(results, wanted)
    if chosen is None:
        index.note("Figs. 2 and 4: no converged start on period 1 of the chosen trial.")
        return
    trial, start = results.trial(chosen["trial_id"]), results.start_result(chosen["best_key"])
    q, time_s = np.asarray(start["q"], float), np.asarray(start["time_s"], float)
    label = f"{chosen['trial_id']} (best start, R² {chosen['best_r2']:.3f})"
    index.figure("fig2_joint_angles", f"Fig. 2: joint angles of {label}, data (red) against "
                 "identified (blue dashed)", figures.joint_angles_figure(trial, q, time_s, label))
    swing = figures.choose_swing(trial, time_s)
    if swing is None:
        index.note("Fig. 4: the trial has no complete right swing in period 1.")
        return
    figure, aimed = figures.stick_figure(trial.participant, q, time_s, start["gains"],
                                         start["swing_path"], swing, "r", chosen["trial_id"])
    path_table = pd.DataFrame({"time_s": time_s[swing[0]:swing[1] + 1], "x_m": aimed[:, 0],
                               "z_m": aimed[:, 1]})
    _write_csv(path_table, index.folder / "fig4_swing_path.csv", index=False)
    index.figure("fig4_stick_plot", f"Fig. 4: one swing of {chosen['trial_id']}, the swing "
                 "path of the identified controller (green) from its start to the predicted "
                 "foot placement", figure, ["fig4_swing_path.csv"])


def _gain_figures(results: StudyResults, index: Report) -> None:
    period1 = results.trials[results.trials["period"] == 1]
    if "mean_similar_P1" not in period1:
        index.note("Fig. 3: no trial has a converged start on period 1.")
        return
    truths = {t: results.truth(t) for t in period1["trial_id"]}
    gains = period1[["trial_id", "participant", "sex", "speed_mps", "mean_similar_P1",
                     "mean_similar_P2"]]
    gains = gains.assign(**{f"truth_{g}": [truths[t][g] if truths.get(t) else math.nan
                                           for t in gains["trial_id"]] for g in ("P1", "P2")})
    _write_csv(gains, index.folder / "fig3_gains.csv", index=False)
    index.figure("fig3_gains_vs_speed", "Fig. 3: P1 and P2 against speed (filled: "
                 "identified, hollow: truth; triangles male, circles female)",
                 figures.gains_vs_speed_figure(period1, truths), ["fig3_gains.csv"])


def _swing_orders(results: StudyResults, index: Report) -> None:
    rows = []
    for trial_id in results.plan["trials"]:
        if not results.has_trial(trial_id):
            continue
        for order, (rms_x, rms_z) in pipeline.swing_path_orders(results.trial(trial_id)).items():
            rows.append({"trial_id": trial_id, "order": order, "rms_x_m": rms_x,
                         "rms_z_m": rms_z})
    if not rows:
        index.note("Fig. 5 / S2: no trial data.")
        return
    orders = pd.DataFrame(rows)
    _write_csv(orders, index.folder / "fig5_swing_orders.csv", index=False)
    index.figure("fig5_swing_path_orders", "Fig. 5 / S2: swing-path fit RMS against the "
                 "polynomial order", figures.swing_orders_figure(orders),
                 ["fig5_swing_orders.csv"])


def _periods(results: StudyResults, index: Report) -> None:
    if len(results.study.periods) < 2:
        index.note("S5: the study identifies one period only (no cross-check).")
        return
    windows = ", ".join(f"period {i + 1} = {p.start_s:g}–{p.end_s:g} s"
                        for i, p in enumerate(results.study.periods))
    gains = tables.period_gains(results)
    index.table("s5_period_gains", f"S5: P1 and P2 (mean of the similar best) per period "
                f"({windows})", gains.set_index("trial_id"), digits=3)
    index.table("s5_anova", "S5: one-way ANOVA (scipy.stats.f_oneway) across periods and "
                "across speeds", tables.anova_table(results), digits=4, index=False)
    index.figure("s5_periods", "S5 (Fig. 8): P1 and P2 on each period",
                 figures.periods_figure(gains, len(results.study.periods)),
                 ["s5_period_gains.csv"])


def write_report(results_dir: str | Path, report_dir: str | Path,
                 figure_trial: str | None = None) -> Path:
    """Write the report of the study under ``results_dir`` into ``report_dir``; returns the
    path of its index.md. ``figure_trial``: the trial of Figs. 2 and 4 (default: the trial
    of median best R² among those with a converged start)."""
    return build_report(results_dir, report_dir, figure_trial).index_path


def build_report(results_dir: str | Path, report_dir: str | Path,
                 figure_trial: str | None = None) -> Report:
    """:func:`write_report`, returning the :class:`Report` (its tables and figures)."""
    results = load_results(results_dir)
    folder = Path(report_dir)
    folder.mkdir(parents=True, exist_ok=True)
    index = Report(folder, f"Study {results.study.name}")
    starts = results.starts
    counts = starts["status"].value_counts().to_dict()
    index.note(f"{len(results.study.trials)} trials × {len(results.study.periods)} periods × "
               f"{results.study.starts} starts = {len(starts)} starts: " + ", ".join(
                   f"{n} {s}" for s, n in counts.items()) + ". Every start: [starts.csv]"
               "(starts.csv).")
    _write_csv(starts.drop(columns=["key"]), folder / "starts.csv", index=False)
    _paper_tables(results, index)
    _trial_figures(results, index, figure_trial)
    _gain_figures(results, index)
    _swing_orders(results, index)
    _periods(results, index)
    failed = starts[starts["status"].isin(["error", "failed"])]
    if len(failed):
        index.table("failures", "Failed starts", failed[
            ["trial_id", "period", "start", "seed", "status", "message"]], index=False)
    index.write()
    return index
