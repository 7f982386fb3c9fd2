"""The paper's evaluation: held-out next-state prediction, controller prediction and one-step
SLIP simulation with the identified controller (falls counted), outlier removal at 3 scaled
MAD, summary statistics, t-tests and paired Wilcoxon signed-rank tests.

Errors are predicted − experimental (a positive mean error is an overestimate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from .errors import IllPosedError, SlipInputError
from .methods import (
    LinearStepController,
    OptimizedStepController,
    SindyStepController,
)
from .model import step

METHODS = ("linear", "optimized", "sindy")
METHOD_LABEL = {"linear": "L", "optimized": "O", "sindy": "S"}
TESTS = {
    "model": ("xdot", "y", "ydot"),
    "controller": ("k", "alpha"),
    "simulation": ("xdot", "y", "ydot"),
}


def scaled_mad_outliers(E: np.ndarray, threshold: float = 3.0) -> np.ndarray:
    """Rows of ``E`` (n × c) with an entry more than ``threshold`` scaled MADs from its column's
    median (Matlab ``rmoutliers`` default: scaled MAD = 1.4826 · median |x - median x|)."""
    E = np.asarray(E, dtype=float)
    if E.ndim == 1:
        E = E[:, None]
    if E.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    med = np.median(E, axis=0)
    smad = 1.4826 * np.median(np.abs(E - med), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.abs(E - med) > threshold * smad
    # (a zero scaled MAD flags every non-median value, as Matlab does)
    return np.any(out, axis=1)


def summary(e: np.ndarray) -> dict:
    """mean signed error, median absolute error, std (n-1), RMSE, n, t-test p (mean = 0)."""
    e = np.asarray(e, dtype=float)
    n = e.shape[0]
    if n == 0:
        nan = float("nan")
        return {"mean": nan, "median_abs": nan, "std": nan, "rmse": nan, "n": 0, "t_p": nan}
    if n > 1 and np.ptp(e) > 0:
        p = float(stats.ttest_1samp(e, 0.0).pvalue)
    else:
        p = float("nan")
    return {
        "mean": float(np.mean(e)),
        "median_abs": float(np.median(np.abs(e))),
        "std": float(np.std(e, ddof=1)) if n > 1 else float("nan"),
        "rmse": float(np.sqrt(np.mean(e**2))),
        "n": int(n),
        "t_p": p,
    }


def wilcoxon_p(a: np.ndarray, b: np.ndarray) -> float:
    """Paired Wilcoxon signed-rank p of |a| vs |b| (NaN if fewer than 2 non-zero pairs)."""
    d = np.abs(a) - np.abs(b)
    if np.count_nonzero(d) < 2:
        return float("nan")
    return float(stats.wilcoxon(np.abs(a), np.abs(b)).pvalue)


@dataclass
class SubjectResult:
    """Fitted methods and per-step errors of one subject."""

    subject: int
    fitted: dict = field(default_factory=dict)  # method -> {"K", "J", "mean", ...} (plain data)
    status: dict = field(default_factory=dict)  # method -> "ok" | "ill-posed: ..."
    errors: dict = field(default_factory=dict)  # (test, method) -> (n_test × c) array (NaN rows
    # in 'simulation' are falls)
    falls: dict = field(default_factory=dict)  # method -> list of fall reasons
    test_index: np.ndarray | None = None  # global pair indices of the test steps
    timings: dict = field(default_factory=dict)


def fit_methods(Qm, Um, Qp, Up, *, sindy_thresholds=None, n_bootstrap=1000, random_state=0,
                methods=METHODS):
    """Fit the requested methods; ill-posed ones are reported (status), not raised."""
    import time

    fitted, status, timings = {}, {}, {}
    for m in methods:
        t = time.perf_counter()
        try:
            if m == "linear":
                est = LinearStepController().fit(Qm, Um, Qp, Up)
            elif m == "optimized":
                est = OptimizedStepController(n_bootstrap=n_bootstrap,
                                              random_state=random_state).fit(Qm, Um, Qp, Up)
            elif m == "sindy":
                tK, tJ = (None, None) if sindy_thresholds is None else sindy_thresholds
                est = SindyStepController(thresholds_K=tK, thresholds_J=tJ,
                                          random_state=random_state).fit(Qm, Um, Qp, Up)
            else:
                raise SlipInputError("method", f"one of {METHODS}", m)
            fitted[m] = est
            status[m] = "ok"
        except IllPosedError as e:
            status[m] = f"ill-posed: {e.reason}"
        timings[m] = time.perf_counter() - t
    return fitted, status, timings


def evaluate_subject(fitted: dict, Qm, Um, Qp, Up):
    """Per-step errors of the three tests for each fitted method on the test pairs."""
    errors, falls = {}, {}
    for m, est in fitted.items():
        errors[("model", m)] = est.predict(Qm, Um) - Qp
        Uhat = est.predict_control(Qm, Um)
        errors[("controller", m)] = Uhat - Up
        sim = np.full((Qm.shape[0], 3), np.nan)
        fl = []
        for i in range(Qm.shape[0]):
            kp, ap = float(Uhat[i, 0]), float(Uhat[i, 1])
            if not (kp > 0 and 0 < ap < math.pi / 2 and math.isfinite(kp)):
                fl.append("invalid_input")  # the controller asked for an impossible leg
                continue
            r = step(Qm[i], Um[i, 0], kp, ap)
            if r.ok:
                sim[i] = r.Q - Qp[i]
            else:
                fl.append(r.fall)
        errors[("simulation", m)] = sim
        falls[m] = fl
    return errors, falls


def pool_errors(results: list[SubjectResult], test: str, method: str):
    """Errors of ``test``/``method`` over all subjects: (E, subject ids, test-step ids); falls
    (NaN rows) dropped."""
    Es, subs, idx = [], [], []
    for r in results:
        E = r.errors.get((test, method))
        if E is None:
            continue
        ok = np.all(np.isfinite(E), axis=1)
        Es.append(E[ok])
        subs.append(np.full(int(ok.sum()), r.subject))
        idx.append(r.test_index[ok])
    if not Es:
        c = len(TESTS[test])
        return np.zeros((0, c)), np.zeros(0, int), np.zeros(0, int)
    return np.vstack(Es), np.concatenate(subs), np.concatenate(idx)


def statistics(results: list[SubjectResult], mad_threshold: float = 3.0):
    """Pooled statistics per test, method and variable after outlier removal, plus the pairwise
    Wilcoxon tests and the fall counts.

    Returns dict with 'summary' (list of rows), 'wilcoxon' (list of rows), 'falls' (dict
    method -> list per subject; None for an ill-posed method) and 'kept' ((test, method) ->
    boolean mask aligned with :func:`pool_errors`)."""
    rows, wil, kept = [], [], {}
    pooled = {}
    for test, names in TESTS.items():
        for m in METHODS:
            E, subs, idx = pool_errors(results, test, m)
            k = ~scaled_mad_outliers(E, mad_threshold)
            kept[(test, m)] = k
            pooled[(test, m)] = (E, subs, idx, k)
            if E.shape[0] == 0:
                continue
            for j, v in enumerate(names):
                s = summary(E[k, j])
                rows.append({"test": test, "method": m, "variable": v,
                             "removed": int((~k).sum()), **s})
        for a_i, a in enumerate(METHODS):
            for b in METHODS[a_i + 1:]:
                if (test, a) not in pooled or (test, b) not in pooled:
                    continue
                Ea, sa, ia, ka = pooled[(test, a)]
                Eb, sb, ib, kb = pooled[(test, b)]
                keya = {(int(s), int(i)): r for r, (s, i) in enumerate(zip(sa, ia, strict=True))
                        if ka[r]}
                pairs = [(keya[(int(s), int(i))], r)
                         for r, (s, i) in enumerate(zip(sb, ib, strict=True))
                         if kb[r] and (int(s), int(i)) in keya]
                if not pairs:
                    continue
                ra = np.array([p[0] for p in pairs])
                rb = np.array([p[1] for p in pairs])
                for j, v in enumerate(names):
                    wil.append({"test": test, "a": a, "b": b, "variable": v,
                                "n_pairs": len(pairs),
                                "median_abs_a": float(np.median(np.abs(Ea[ra, j]))),
                                "median_abs_b": float(np.median(np.abs(Eb[rb, j]))),
                                "p": wilcoxon_p(Ea[ra, j], Eb[rb, j])})
    falls = {}
    for m in METHODS:
        falls[m] = [len(r.falls[m]) if m in r.falls else None for r in results]
    return {"summary": rows, "wilcoxon": wil, "falls": falls, "kept": kept}


def k_errors(results: list[SubjectResult], truth_K: np.ndarray | None):
    """Relative Frobenius error ||K - K_true|| / ||K_true|| per subject and method."""
    out = []
    for r in results:
        row = {"subject": r.subject}
        for m in METHODS:
            f = r.fitted.get(m)
            if truth_K is None or f is None:
                row[m] = None
            else:
                Kt = truth_K[r.subject]
                row[m] = float(np.linalg.norm(np.asarray(f["K"]) - Kt) / np.linalg.norm(Kt))
        out.append(row)
    return out
