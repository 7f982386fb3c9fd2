"""The study report on a fabricated results folder: every table's numbers and every figure's
plotted arrays against the results they come from."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from _study_data import fabricated_results
from scipy.stats import f_oneway

from pinid.anthropometry import table1_participant
from pinid.controller import ankle_relative_to_pelvis
from pinid.study import table1_study
from pinid.study.plan import make_plan
from pinid.study.report import build_report


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    study = table1_study(participants=["F1", "M5"], speeds_mps=[0.8, 1.2], duration_s=2.0,
                         starts=3)
    written = fabricated_results(folder / "results", study)
    report = build_report(folder / "results", folder / "report")
    return study, written, report, folder / "report"


def _similar(study, trial_id, period_index, gain):
    """The fabricated similar best's values of ``gain``: starts 1 and 2 (the third is 10 %
    worse), only start 1 on M5_0.8's period 1."""
    spec = next(t for t in study.trials if t.trial_id == trial_id)
    starts = [0] if (period_index == 0 and trial_id == "M5_0.8") else [0, 1]
    return [spec.gains[gain] * (1 + 0.01 * (k + 1) + 0.02 * period_index) for k in starts]


def test_tables_2_to_5_hold_the_paper_statistics(made):
    study, _, report, folder = made
    table2 = pd.read_csv(folder / "table2_best_r2.csv", index_col=0)
    assert list(table2.columns) == ["F1", "M5"] and list(table2.index) == ["0.8 m/s", "1.2 m/s"]
    assert math.isnan(table2.loc["0.8 m/s", "F1"])  # no converged start
    assert table2.loc["0.8 m/s", "M5"] == pytest.approx(0.99)  # its only converged start
    assert table2.loc["1.2 m/s", "F1"] == pytest.approx(0.99)
    table3 = pd.read_csv(folder / "table3_similar_best.csv", index_col=0)
    assert math.isnan(table3.loc["0.8 m/s", "F1"])
    assert table3.loc["0.8 m/s", "M5"] == 1 and table3.loc["1.2 m/s", "M5"] == 2
    for number, gain in ((4, "P1"), (5, "P2")):
        table = pd.read_csv(folder / f"table{number}_std_{gain}.csv", index_col=0)
        values = _similar(study, "F1_1.2", 0, gain)
        expected = 100 * np.std(values, ddof=1) / np.mean(values)
        assert table.loc["1.2 m/s", "F1"] == pytest.approx(expected, rel=1e-5)
        assert math.isnan(table.loc["0.8 m/s", "M5"])  # one similar best
    markdown = (folder / "table2_best_r2.md").read_text()
    assert "| 0.8 m/s | N/A | 0.990 |" in markdown


def test_the_recovery_table_compares_the_best_start_with_the_truth(made):
    study, _, _, folder = made
    recovery = pd.read_csv(folder / "recovery.csv")
    assert set(recovery["trial_id"]) == {"F1_1.2", "M5_0.8", "M5_1.2"}
    row = recovery[(recovery["trial_id"] == "M5_0.8") & (recovery["gain"] == "Kp_hip")].iloc[0]
    truth = next(t for t in study.trials if t.trial_id == "M5_0.8").gains["Kp_hip"]
    assert row["truth"] == pytest.approx(truth)
    assert row["identified"] == pytest.approx(1.01 * truth)
    assert row["error_pct"] == pytest.approx(1.0)
    assert row["standard_error"] == pytest.approx(0.0101 * truth)
    assert row["error_in_se"] == pytest.approx(0.01 / 0.0101)


def test_s5_gains_per_period_and_their_anova(made):
    study, _, _, folder = made
    gains = pd.read_csv(folder / "s5_period_gains.csv", index_col=0)
    assert gains.loc["M5_1.2", "P2_period3"] == pytest.approx(
        np.mean(_similar(study, "M5_1.2", 2, "P2")))
    assert math.isnan(gains.loc["F1_0.8", "P1_period1"])
    anova = pd.read_csv(folder / "s5_anova.csv")
    for gain in ("P1", "P2"):
        periods = [gains[f"{gain}_period{p}"].dropna().to_numpy() for p in (1, 2, 3)]
        row = anova[(anova["gain"] == gain) & (anova["factor"] == "period")].iloc[0]
        expected = f_oneway(*periods)
        assert row["F"] == pytest.approx(expected.statistic)
        assert row["p"] == pytest.approx(expected.pvalue)
        speeds = [gains[gains["speed_mps"] == v][f"{gain}_period1"].dropna().to_numpy()
                  for v in (0.8, 1.2)]
        row = anova[(anova["gain"] == gain) & (anova["factor"] == "speed")].iloc[0]
        assert len(speeds[0]) == 1 and len(speeds[1]) == 2
        assert row["p"] == pytest.approx(f_oneway(*speeds).pvalue)


def _line(figure, gid):
    found = [line for axis in figure.axes for line in axis.get_lines() if line.get_gid() == gid]
    assert len(found) == 1, f"{gid}: {len(found)} lines"
    return found[0]


def test_fig3_plots_the_similar_best_means_against_speed_with_the_truth_hollow(made):
    study, _, report, folder = made
    figure = report.figures["fig3_gains_vs_speed"]
    data = pd.read_csv(folder / "fig3_gains.csv")
    for participant, marker in (("F1", "o"), ("M5", "^")):
        for gain in ("P1", "P2"):
            line = _line(figure, f"{participant} {gain} identified")
            rows = data[(data["participant"] == participant)
                        & data[f"mean_similar_{gain}"].notna()]
            np.testing.assert_allclose(line.get_xdata(), rows["speed_mps"])
            np.testing.assert_allclose(line.get_ydata(), rows[f"mean_similar_{gain}"])
            assert line.get_marker() == marker and line.get_linestyle() == "--"
            truth = _line(figure, f"{participant} {gain} truth")
            expected = [t.gains[gain] for t in study.trials if t.participant == participant]
            np.testing.assert_allclose(truth.get_ydata(), expected)
            assert truth.get_markerfacecolor() == "none" and truth.get_marker() == marker
    m5 = _line(figure, "M5 P1 identified").get_ydata()
    assert m5[0] == pytest.approx(np.mean(_similar(study, "M5_0.8", 0, "P1")))
    assert len(_line(figure, "F1 P1 identified").get_xdata()) == 1  # 0.8 m/s: N/A
    grey = _line(figure, "P1 capture point")
    assert list(grey.get_ydata()) == [1.0, 1.0] and grey.get_color() == "0.6"
    assert figure.axes[0].get_xlabel() == "belt speed (m/s)"


def test_fig2_plots_the_trial_data_against_the_best_start(made):
    study, written, report, _ = made
    figure = report.figures["fig2_joint_angles"]
    title = figure.get_suptitle()
    trial_id = title.split(" ")[0]
    best = next(r for r in written.values() if r["trial_id"] == trial_id
                and r["period_index"] == 0 and r["start_index"] == 0)
    q = np.degrees(np.asarray(best["q"]))
    for index, joint in enumerate(("r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle")):
        identified = _line(figure, f"{joint} identified")
        np.testing.assert_allclose(identified.get_xdata(), best["time_s"])
        np.testing.assert_allclose(identified.get_ydata(), q[:, 3 + index])
        data = _line(figure, f"{joint} data").get_ydata()
        # the fabricated identified motion is the data shifted by 0.05° (start 1)
        np.testing.assert_allclose(q[:, 3 + index] - data, 0.05, atol=1e-9)


def test_fig4_shows_the_identified_swing_and_the_controllers_path(made):
    _, written, report, folder = made
    figure = report.figures["fig4_stick_plot"]
    path = pd.read_csv(folder / "fig4_swing_path.csv")
    aimed = _line(figure, "swing path")
    np.testing.assert_allclose(aimed.get_xdata(), path["x_m"])
    np.testing.assert_allclose(aimed.get_ydata(), path["z_m"])
    ankle = _line(figure, "swing ankle")
    trial_id = report.figures["fig2_joint_angles"].get_suptitle().split(" ")[0]
    best = next(r for r in written.values() if r["trial_id"] == trial_id
                and r["period_index"] == 0 and r["start_index"] == 0)
    q, time_s = np.asarray(best["q"]), np.asarray(best["time_s"])
    nodes = [int(np.argmin(abs(time_s - t))) for t in path["time_s"]]
    p = table1_participant(trial_id.split("_")[0])
    x, z = ankle_relative_to_pelvis(q[nodes].T, "r", p.segment_length_m("thigh"),
                                    p.segment_length_m("shank"))
    x, z = (np.asarray(c, float).ravel() for c in (x, z))
    np.testing.assert_allclose(ankle.get_xdata(), q[nodes, 0] + x, atol=1e-12)
    np.testing.assert_allclose(ankle.get_ydata(), q[nodes, 1] + z, atol=1e-12)
    # the path starts where the swing ankle is at toe-off (to 1 µm: the controller's IK
    # limits the reach smoothly) and its end point is the path's last point
    ends = _line(figure, "swing start and end")
    assert ends.get_xdata()[0] == pytest.approx(ankle.get_xdata()[0], abs=1e-6)
    assert ends.get_ydata()[0] == pytest.approx(ankle.get_ydata()[0], abs=1e-6)
    assert ends.get_xdata()[1] == pytest.approx(path["x_m"].iloc[-1])


def test_fig5_and_s5_plot_their_csvs(made):
    _, _, report, folder = made
    orders = pd.read_csv(folder / "fig5_swing_orders.csv")
    assert sorted(orders["order"].unique()) == [1, 2, 3, 4, 5, 6]
    assert len(orders) == 4 * 6 and (orders["rms_x_m"] > 0).all()
    figure = report.figures["fig5_swing_path_orders"]
    mean = orders.groupby("order")["rms_z_m"].mean()
    line = _line(figure, "mean rms_z_m")
    np.testing.assert_allclose(np.asarray(line.get_ydata(), float), 1000 * mean.to_numpy())
    gains = pd.read_csv(folder / "s5_period_gains.csv", index_col=0)
    s5 = report.figures["s5_periods"]
    line = _line(s5, "M5_1.2 P2")
    np.testing.assert_allclose(line.get_xdata(), [1, 2, 3])
    expected = gains.loc["M5_1.2", ["P2_period1", "P2_period2", "P2_period3"]]
    np.testing.assert_allclose(line.get_ydata(), expected.to_numpy(float))


def test_index_links_every_file_and_each_link_exists(made):
    _, _, report, folder = made
    index = (folder / "index.md").read_text()
    links = set(re.findall(r"\]\(([^)]+)\)", index))
    assert all((folder / link).is_file() for link in links)
    files = {p.name for p in folder.iterdir() if p.name != "index.md"}
    assert files == links
    assert "24 error" not in index and "1 error" in index  # the raised start
    starts = pd.read_csv(folder / "starts.csv")
    assert len(starts) == len(make_plan(made[0]).starts)
    assert (starts["status"] == "error").sum() == 1
    assert starts.loc[starts["status"] == "error", "message"].iloc[0] == "RuntimeError: boom"


def test_a_gain_on_its_bound_has_no_standard_error_in_the_recovery_table(tmp_path):
    """The flag as stored by a start, and found from the gains and the bounds for a start
    stored before the flags."""
    from pinid.study import tables
    from pinid.study.results import load_results
    from pinid.study.store import ResultStore

    study = table1_study(participants=["F1", "M5"], speeds_mps=[0.8, 1.2], duration_s=2.0,
                         starts=3)
    written = fabricated_results(tmp_path, study)
    store = ResultStore(tmp_path)
    first = {r["trial_id"]: key for key, r in written.items()
             if r["period_index"] == 0 and r["start_index"] == 0}
    flagged = written[first["M5_0.8"]] | {"gains_on_bound": {"Kp_hip": "upper"}}
    flagged["gains"] = flagged["gains"] | {"Kp_hip": 5000.0}
    store.write("starts", first["M5_0.8"], flagged)
    old = written[first["F1_1.2"]]
    old["gains"] = old["gains"] | {"Kd_knee": 100.0}  # no gains_on_bound key: an old start
    store.write("starts", first["F1_1.2"], old)
    results = load_results(tmp_path)
    recovery = tables.recovery_table(results).set_index(["trial_id", "gain"])
    assert recovery.loc[("M5_0.8", "Kp_hip"), "on_bound"] == "upper"
    assert recovery.loc[("F1_1.2", "Kd_knee"), "on_bound"] == "lower"
    for cell in (("M5_0.8", "Kp_hip"), ("F1_1.2", "Kd_knee")):
        assert math.isnan(recovery.loc[cell, "standard_error"])
        assert math.isnan(recovery.loc[cell, "error_in_se"])
    assert recovery.loc[("M5_0.8", "Kd_hip"), "on_bound"] == ""
    assert recovery.loc[("M5_0.8", "Kd_hip"), "standard_error"] > 0
    text = tables.markdown(recovery.reset_index(), 4, index=False)
    assert re.search(r"\| M5_0.8 \| Kp_hip \| [\d.]+ \| 5000.0000 \| N/A \| upper \|", text)
