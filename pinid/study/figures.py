"""The paper's figures from a study's results (matplotlib, Agg).

Every plotted series carries a ``gid`` naming what it shows (e.g. ``"F1 P1 identified"``), so
tests read the arrays back from the artists and compare them with the study's results.

- Fig. 2: one trial's six leg joint angles, data against the best start's identified motion.
- Fig. 3: P1 and P2 against speed per participant (mean of the similar best); male
  participants triangles, female circles, a dashed line per participant, the capture-point
  value 1 as a grey line, the truth as hollow markers.
- Fig. 4: a stick plot of one swing of the identified motion with the swing path the
  identified controller aims at and its start and end points.
- Fig. 5 / S2: the swing-path fit RMS against the polynomial order 1–6.
- S5 (Fig. 8): P1 and P2 of every trial on each period.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import pipeline

MARKERS = {"male": "^", "female": "o", "unspecified": "s"}
ANGLE_LABELS = {"hip": "hip flexion", "knee": "knee flexion", "ankle": "ankle plantarflexion"}
STICK_FRAMES = 8


def _figure(rows: int, columns: int, size):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, layout="constrained")
    return figure, figure.subplots(rows, columns, squeeze=False)


def joint_angles_figure(trial, identified_q: np.ndarray, time_s: np.ndarray, title: str):
    """Fig. 2: the six leg joint angles (deg) of ``trial`` against the identified motion."""
    names = pipeline.coordinate_names()
    figure, axes = _figure(3, 2, (10, 8))
    inside = (trial.time_s >= time_s[0] - 1e-9) & (trial.time_s <= time_s[-1] + 1e-9)
    for column, side in enumerate(("r", "l")):
        for row, joint in enumerate(("hip", "knee", "ankle")):
            axis, index = axes[row][column], names.index(f"{side}_{joint}")
            axis.plot(trial.time_s[inside], np.degrees(trial.q[inside, index]), "r-",
                      label="data", gid=f"{side}_{joint} data")
            axis.plot(time_s, np.degrees(identified_q[:, index]), "b--", label="identified",
                      gid=f"{side}_{joint} identified")
            axis.set_title(f"{'right' if side == 'r' else 'left'} {ANGLE_LABELS[joint]}")
            axis.set_ylabel("angle (deg)")
            if row == 2:
                axis.set_xlabel("time (s)")
    axes[0][0].legend()
    figure.suptitle(title)
    return figure


def gains_vs_speed_figure(trials: pd.DataFrame, truths: dict[str, dict[str, float]]):
    """Fig. 3 from period-1 trial summaries (``mean_similar_P1/P2``) and true gains by
    trial id; trials without a converged start are left out."""
    figure, axes = _figure(1, 2, (11, 4.5))
    for axis, gain, title in zip(axes[0], ("P1", "P2"), ("position gain P1",
                                                         "velocity gain P2"), strict=True):
        axis.axhline(1.0, color="0.6", linewidth=1.5, gid=f"{gain} capture point",
                     label="capture point (1)")
        for number, (participant, group) in enumerate(trials.groupby("participant",
                                                                     sort=False)):
            group = group.sort_values("speed_mps")
            marker = MARKERS.get(group["sex"].iloc[0], "s")
            colour = f"C{number % 10}"
            found = group[group["best_key"].notna()]
            axis.plot(found["speed_mps"], found[f"mean_similar_{gain}"], linestyle="--",
                      marker=marker, color=colour, markerfacecolor=colour,
                      label=participant, gid=f"{participant} {gain} identified")
            true = [(s, truths[t][gain]) for s, t in zip(group["speed_mps"],
                                                          group["trial_id"], strict=True)
                    if truths.get(t)]
            if true:
                speeds, values = zip(*true, strict=True)
                axis.plot(speeds, values, linestyle="none", marker=marker, color=colour,
                          markerfacecolor="none", gid=f"{participant} {gain} truth")
        axis.set_xlabel("belt speed (m/s)")
        axis.set_ylabel(f"{gain} (–)")
        axis.set_title(title)
    axes[0][1].plot([], [], linestyle="none", marker="o", color="k", markerfacecolor="none",
                    label="truth (hollow)")
    axes[0][1].legend(fontsize="small", ncol=2)
    figure.suptitle("Identified foot-placement gains (mean of the similar best)")
    return figure


def choose_swing(trial, time_s: np.ndarray, side: str = "r") -> tuple[int, int] | None:
    """Node indices (toe-off, heel strike) of the middle complete ``side`` swing inside
    ``time_s`` (toe-off at the last node at or before the event, heel strike at the first at
    or after it, as pinid's phases); None if there is none."""
    events = trial.events[side]
    swings = []
    for toe_off in events.toe_off_s:
        later = events.heel_strike_s[events.heel_strike_s > toe_off]
        if toe_off >= time_s[0] and len(later) and later[0] <= time_s[-1]:
            start = int(np.searchsorted(time_s, toe_off + 1e-9) - 1)
            end = int(np.searchsorted(time_s, later[0] - 1e-9))
            if end - start >= 3:
                swings.append((start, end))
    return swings[len(swings) // 2] if swings else None


def stick_figure(person, q: np.ndarray, time_s: np.ndarray, gains: dict, path: dict,
                 swing: tuple[int, int], side: str, title: str):
    """Fig. 4: the identified motion through one swing (frames of the stick figure, the
    swing ankle's path in red) and the swing path the controller aims at (green dashed),
    from its start to the foot placement it predicts at touchdown (green dots)."""
    start, end = swing
    h = time_s[1] - time_s[0]
    v = np.vstack([np.zeros((1, q.shape[1])), np.diff(q, axis=0) / h])  # backward Euler
    v[0] = v[1]
    points = pipeline.stick_figure(person, q)
    aimed = pipeline.swing_reference(person, q, v, side, start, end, time_s, gains, path)
    stance = "l" if side == "r" else "r"
    figure, axes = _figure(1, 1, (8, 6))
    axis = axes[0][0]
    for k in np.unique(np.linspace(start, end, STICK_FRAMES).round().astype(int)):
        shade = 0.25 + 0.75 * (k - start) / (end - start)
        for leg, colour in ((side, "r"), (stance, "b")):
            chain = [points[n][k] for n in ("hip", f"{leg}_knee", f"{leg}_ankle",
                                            f"{leg}_heel", f"{leg}_toe", f"{leg}_ankle")]
            axis.plot(*np.array(chain).T, color=colour, alpha=shade, linewidth=1.5)
        axis.plot(*np.array([points["hip"][k], points["head"][k]]).T, color="k",
                  alpha=shade, linewidth=1.5)
    ankle = points[f"{side}_ankle"][start:end + 1]
    axis.plot(ankle[:, 0], ankle[:, 1], "r-", linewidth=1, gid="swing ankle",
              label="swing ankle (identified motion)")
    axis.plot(aimed[:, 0], aimed[:, 1], "g--", linewidth=2, gid="swing path",
              label="swing path of the identified controller")
    axis.plot(aimed[[0, -1], 0], aimed[[0, -1], 1], "go", markersize=8,
              gid="swing start and end", label="swing start, predicted foot placement")
    axis.set_aspect("equal")
    axis.set_xlabel("x (m, treadmill frame)")
    axis.set_ylabel("z (m)")
    axis.legend(fontsize="small", loc="upper right")
    axis.set_title(f"{title}: {'right' if side == 'r' else 'left'} swing "
                   f"{time_s[start]:.2f}–{time_s[end]:.2f} s")
    return figure, aimed


def swing_orders_figure(orders: pd.DataFrame):
    """Fig. 5 / S2 from ``orders`` (columns trial_id, order, rms_x_m, rms_z_m): the fit
    RMS (mm) per order, mean ± standard deviation over the trials and each trial thin."""
    figure, axes = _figure(1, 2, (10, 4))
    for axis, column, title in zip(axes[0], ("rms_x_m", "rms_z_m"),
                                   ("forward (x)", "vertical (z)"), strict=True):
        for trial_id, group in orders.groupby("trial_id", sort=False):
            axis.plot(group["order"], 1000 * group[column], color="0.7", linewidth=0.8,
                      gid=f"{trial_id} {column}")
        summary = orders.groupby("order")[column].agg(["mean", "std"]).fillna(0.0)
        bars = axis.errorbar(summary.index, 1000 * summary["mean"],
                             yerr=1000 * summary["std"], color="k", marker="o", capsize=3,
                             label="mean ± sd over trials")
        bars.lines[0].set_gid(f"mean {column}")
        axis.set_xlabel("polynomial order")
        axis.set_ylabel("RMS of the fit (mm)")
        axis.set_title(f"swing path {title}")
        axis.set_xticks(sorted(orders["order"].unique()))
    axes[0][0].legend()
    return figure


def periods_figure(gains: pd.DataFrame, period_count: int):
    """S5 (Fig. 8) from :func:`~pinid.study.tables.period_gains`: each trial's P1 and P2
    against the period, one line per trial, colour by speed."""
    figure, axes = _figure(1, 2, (11, 4.5))
    speeds = sorted(gains["speed_mps"].unique())
    periods = np.arange(1, period_count + 1)
    for axis, gain in zip(axes[0], ("P1", "P2"), strict=True):
        for _, row in gains.iterrows():
            values = [row.get(f"{gain}_period{p}", np.nan) for p in periods]
            colour = f"C{speeds.index(row['speed_mps']) % 10}"
            axis.plot(periods, values, marker="o", color=colour, linewidth=1,
                      gid=f"{row['trial_id']} {gain}")
        for number, speed in enumerate(speeds):
            axis.plot([], [], color=f"C{number % 10}", marker="o", label=f"{speed:.1f} m/s")
        axis.set_xticks(periods)
        axis.set_xlabel("period")
        axis.set_ylabel(f"{gain} (–)")
        axis.set_title(f"{gain} on each period (mean of the similar best)")
    axes[0][0].legend()
    return figure
