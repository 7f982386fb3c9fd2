"""Report of a SLIP study: Tables 2–6 of the paper as CSV and Markdown, per-step errors,
K-recovery errors, figures (PNG) and ``identified.json``.

CSV tables hold raw normalised values (l0 = m = g = 1; alpha in rad); the Markdown tables follow
the paper's scaling (Tables 3 and 5 × 10³; Table 4: k as is, alpha × 10³). Every file is written
to a temporary name in the output folder and renamed.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_target, write_text_atomic
from .evaluation import METHOD_LABEL, METHODS, TESTS, pool_errors
from .pipeline import StudyResult

STAT_KEYS = ("mean", "median_abs", "std", "rmse")
STAT_LABEL = {"mean": "μ", "median_abs": "|μ|", "std": "σ", "rmse": "RMSE"}
TABLES = {
    "model": ("table3_model", "J", "Table 3: identified models, next state ΔQ⁺ from ΔQ⁻, ΔU⁻"),
    "controller": ("table4_controller", "K", "Table 4: identified controllers, ΔU⁺ from ΔQ⁻, ΔU⁻"),
    "simulation": ("table5_simulation", "J",
                   "Table 5: controllers in a one-step SLIP simulation, ΔQ⁺"),
}
MD_SCALE = {
    "model": {"xdot": 1e3, "y": 1e3, "ydot": 1e3},
    "controller": {"k": 1.0, "alpha": 1e3},
    "simulation": {"xdot": 1e3, "y": 1e3, "ydot": 1e3},
}


# ------------------------------------------------------------------------------ file helpers
def _csv_text(header, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in r])
    return buf.getvalue()


def _md_table(header, rows) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(v) for v in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _fmt(v, scale=1.0, digits=3):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{v * scale:.{digits}g}"


def _fmt_p(p):
    if p is None or not np.isfinite(p):
        return "–"
    return "<1e-3" if p < 1e-3 else f"{p:.3f}"


# ------------------------------------------------------------------------------------ tables
def stat_table(study: StudyResult, test: str):
    """Rows (one per method) of Table 3/4/5 with raw values: header, rows."""
    names = TESTS[test]
    by = {(r["method"], r["variable"]): r for r in study.stats["summary"] if r["test"] == test}
    header = ["system", "n", "removed"]
    for v in names:
        header += [f"{v}_{k}" for k in STAT_KEYS] + [f"{v}_t_p"]
    rows = []
    for m in METHODS:
        first = by.get((m, names[0]))
        row = [TABLES[test][1] + METHOD_LABEL[m], first["n"] if first else 0,
               first["removed"] if first else None]
        for v in names:
            r = by.get((m, v))
            row += [r[k] if r else None for k in STAT_KEYS] + [r["t_p"] if r else None]
        rows.append(row)
    return header, rows


def stat_table_md(study: StudyResult, test: str) -> str:
    names = TESTS[test]
    by = {(r["method"], r["variable"]): r for r in study.stats["summary"] if r["test"] == test}
    header = ["system"]
    for v in names:
        sc = MD_SCALE[test][v]
        unit = f" (×10^{int(round(np.log10(sc)))})" if sc != 1 else ""
        header += [f"Δ{v} {STAT_LABEL[k]}{unit}" for k in STAT_KEYS] + [f"Δ{v} t-test p"]
    header += ["n", "outliers removed"]
    rows = []
    for m in METHODS:
        row = [TABLES[test][1] + METHOD_LABEL[m]]
        first = by.get((m, names[0]))
        for v in names:
            r = by.get((m, v))
            sc = MD_SCALE[test][v]
            row += [_fmt(r[k] if r else None, sc) for k in STAT_KEYS]
            row += [_fmt_p(r["t_p"]) if r else "–"]
        row += [first["n"] if first else 0, first["removed"] if first else "–"]
        rows.append(row)
    return f"### {TABLES[test][2]}\n\n" + _md_table(header, rows)


def falls_table(study: StudyResult):
    S = len(study.results)
    header = ["controller"] + [str(r.subject + 1) for r in study.results] + ["total"]
    rows = []
    for m in METHODS:
        row = ["K" + METHOD_LABEL[m]]
        tot = 0
        for r in study.results:
            if r.status.get(m, "ok") != "ok":
                row.append("ill-posed")
            else:
                n = len(r.falls.get(m, []))
                tot += n
                row.append(n)
        rows.append(row + [tot])
    assert len(header) == S + 2
    return header, rows


def wilcoxon_table(study: StudyResult):
    header = ["test", "variable", "a", "b", "n_pairs", "median_abs_a", "median_abs_b", "p"]
    rows = [[w["test"], w["variable"], w["a"], w["b"], w["n_pairs"], w["median_abs_a"],
             w["median_abs_b"], w["p"]] for w in study.stats["wilcoxon"]]
    return header, rows


def thresholds_table(study: StudyResult):
    th = study.thresholds
    header = ["associated variable", "lambda_SINDY"]
    rows = [[v, float(t)] for v, t in zip(("xdot", "y", "ydot"), th["J"], strict=True)]
    rows += [[v, float(t)] for v, t in zip(("k", "alpha"), th["K"], strict=True)]
    return header, rows


def k_error_table(study: StudyResult):
    header = ["subject"] + [f"{m}_K_rel_error" for m in METHODS] + [f"{m}_status" for m in METHODS]
    rows = []
    for ke, r in zip(study.k_errors, study.results, strict=True):
        rows.append([r.subject + 1] + [ke[m] for m in METHODS]
                    + [r.status.get(m, "not run") for m in METHODS])
    return header, rows


def errors_rows(study: StudyResult, test: str):
    """Per-step errors with the outlier flag used for the statistics."""
    names = TESTS[test]
    header = ["method", "subject", "pair", "fall"] + [f"e_{v}" for v in names] + ["kept"]
    rows = []
    for m in METHODS:
        E, subs, idx = pool_errors(study.results, test, m)
        kept = study.stats["kept"].get((test, m), np.zeros(0, bool))
        for e, s, i, k in zip(E, subs, idx, kept, strict=True):
            rows.append([m, int(s), int(i), ""] + [float(x) for x in e] + [int(bool(k))])
        if test == "simulation":
            for r in study.results:
                Es = r.errors.get((test, m))
                if Es is None:
                    continue
                bad = np.nonzero(~np.all(np.isfinite(Es), axis=1))[0]
                reasons = iter(r.falls.get(m, []))
                for b in bad:
                    rows.append([m, r.subject, int(r.test_index[b]), next(reasons, "fall")]
                                + [""] * len(names) + [""])
    return header, rows


# ------------------------------------------------------------------------------------ figures
def _savefig(fig, path: Path):
    with atomic_target(path, suffix=".png") as temporary:
        fig.savefig(temporary, dpi=110, format="png")


def error_figure(study: StudyResult, test: str, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = TESTS[test]
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), squeeze=False)
    for j, v in enumerate(names):
        ax = axes[0, j]
        data, labels = [], []
        for m in METHODS:
            E, _, _ = pool_errors(study.results, test, m)
            k = study.stats["kept"].get((test, m))
            if E.shape[0] == 0:
                continue
            data.append(E[k, j] * MD_SCALE[test][v])
            labels.append(TABLES[test][1] + METHOD_LABEL[m])
        if data:
            ax.boxplot(data, showfliers=False)
            ax.set_xticks(range(1, len(labels) + 1), labels)
        ax.axhline(0, color="0.6", lw=0.8)
        sc = MD_SCALE[test][v]
        ax.set_title(f"Δ{v}⁺ error" + (f" (×10^{int(np.log10(sc))})" if sc != 1 else ""))
    fig.suptitle(TABLES[test][2], fontsize=9)
    fig.tight_layout()
    _savefig(fig, path)
    plt.close(fig)


def sweep_figure(study: StudyResult, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ps = [p for p in study.thresholds.get("per_subject", []) if p.get("grid") is not None]
    if not ps:
        return False
    p = ps[0]
    fig, ax = plt.subplots(figsize=(6, 3.8))
    for i, v in enumerate(("xdot", "y", "ydot")):
        ax.loglog(p["grid"], p["err_J"][:, i], label=f"Δ{v}⁺")
    for i, v in enumerate(("k", "alpha")):
        ax.loglog(p["grid"], p["err_K"][:, i], "--", label=f"Δ{v}⁺")
    ax.set_xlabel("λ_SINDY")
    ax.set_ylabel("held-out RMSE")
    ax.set_title(f"SINDY threshold sweep, subject {p['subject'] + 1} (Figure 2)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _savefig(fig, path)
    plt.close(fig)
    return True


# ------------------------------------------------------------------------------ identified.json
def _tolist(a):
    return None if a is None else np.asarray(a, dtype=float).tolist()


def identified(study: StudyResult) -> list[dict]:
    d = study.data
    out = []
    for r, ke in zip(study.results, study.k_errors, strict=True):
        s = r.subject
        item = {"subject": s + 1, "l0_m": float(d.l0[s]), "mass_kg": float(d.mass[s])}
        if "K" in d.truth:
            item["truth"] = {"K": _tolist(d.truth["K"][s]), "J": _tolist(d.truth["J"][s]),
                             "z_star": _tolist(d.truth["z_star"][s])}
        for m in METHODS:
            st = r.status.get(m, "not run")
            f = r.fitted.get(m)
            if f is None:
                item[m] = {"status": st}
                continue
            e = {"status": st, "K": _tolist(f["K"]), "J": _tolist(f["J"]),
                 "mean": _tolist(f["mean"]), "K_rel_error": ke[m]}
            if m == "optimized":
                e.update(A=_tolist(f["A"]), B=_tolist(f["B"]), periodic_gait=_tolist(f["gait_z"]),
                         periodic_gait_radius=float(f["gait_radius"]))
            if m == "sindy":
                e.update(note="K, J: linearisation at the mean; coef_*: sparse SINDY coefficients",
                         coef_K=_tolist(f["coef_K"]), coef_J=_tolist(f["coef_J"]),
                         feature_names_K=f["feature_names_K"],
                         feature_names_J=f["feature_names_J"], n_terms=f["n_terms"],
                         library_condition=f["condition"])
            item[m] = e
        out.append(item)
    return out


# ----------------------------------------------------------------------------------- driver
def write_report(study: StudyResult, out_dir) -> dict:
    """Write every table, figure and ``identified.json`` into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    md = ["# SLIP step-to-step identification report\n",
          f"{len(study.results)} subjects; {int(study.data.test.sum())} held-out steps. "
          "Errors are predicted − experimental, normalised units (l0 = m = g = 1), outliers "
          "removed at 3 scaled MAD per test and method (pooled over subjects).\n"]
    for test, (stem, _, _) in TABLES.items():
        h, rows = stat_table(study, test)
        write_text_atomic(out / f"{stem}.csv", _csv_text(h, rows))
        tmd = stat_table_md(study, test)
        write_text_atomic(out / f"{stem}.md", tmd)
        md.append(tmd)
        eh, er = errors_rows(study, test)
        write_text_atomic(out / f"errors_{test}.csv", _csv_text(eh, er))
        paths[stem] = out / f"{stem}.csv"
    h, rows = falls_table(study)
    write_text_atomic(out / "table6_falls.csv", _csv_text(h, rows))
    t6 = "### Table 6: falls in one-step simulations (per subject)\n\n" + _md_table(h, rows)
    write_text_atomic(out / "table6_falls.md", t6)
    md.append(t6)
    h, rows = thresholds_table(study)
    write_text_atomic(out / "table2_thresholds.csv", _csv_text(h, rows))
    t2 = ("### Table 2: SINDY thresholds (logarithmic mean of the per-subject knees)\n\n"
          + _md_table(h, [[a, f"{b:.3g}"] for a, b in rows]))
    write_text_atomic(out / "table2_thresholds.md", t2)
    md.append(t2)
    h, rows = k_error_table(study)
    write_text_atomic(out / "k_errors.csv", _csv_text(h, rows))
    tk = ("### Controller recovery: ||K − K_true||_F / ||K_true||_F\n\n"
          + _md_table(h, [[r[0]] + [_fmt(v, 1, 3) for v in r[1:4]] + r[4:] for r in rows]))
    write_text_atomic(out / "k_errors.md", tk)
    md.append(tk)
    h, rows = wilcoxon_table(study)
    write_text_atomic(out / "wilcoxon.csv", _csv_text(h, rows))
    tw = ("### Paired Wilcoxon signed-rank tests on |error|\n\n"
          + _md_table(h, [r[:5] + [_fmt(r[5]), _fmt(r[6]), _fmt_p(r[7])] for r in rows]))
    write_text_atomic(out / "wilcoxon.md", tw)
    md.append(tw)
    for test, fig in (("model", "fig3_model_errors.png"),
                      ("controller", "fig4_controller_errors.png"),
                      ("simulation", "fig5_simulation_errors.png")):
        error_figure(study, test, out / fig)
        paths[fig] = out / fig
    if sweep_figure(study, out / "fig2_threshold_sweep.png"):
        paths["fig2"] = out / "fig2_threshold_sweep.png"
    write_text_atomic(out / "identified.json", json.dumps(identified(study), indent=1))
    paths["identified"] = out / "identified.json"
    tm = study.timings
    md.append(f"Run time: {tm.get('total', float('nan')):.1f} s "
              f"(threshold sweep {tm.get('sweep', float('nan')):.1f} s, fit + evaluation "
              f"{tm.get('fit_evaluate', float('nan')):.1f} s).\n")
    write_text_atomic(out / "report.md", "\n".join(md))
    paths["report"] = out / "report.md"
    return paths
