"""The whole study: SINDY threshold selection across subjects, fitting the three methods per
subject, held-out evaluation and pooled statistics."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import IllPosedError
from .evaluation import (
    METHODS,
    SubjectResult,
    evaluate_subject,
    fit_methods,
    k_errors,
    statistics,
)
from .methods import SindyStepController
from .synth import SynthData, _run_jobs


@dataclass
class StudyResult:
    results: list[SubjectResult]
    stats: dict
    k_errors: list[dict]
    thresholds: dict  # {"K": (2,), "J": (3,), "per_subject": [...]}
    data: SynthData
    timings: dict = field(default_factory=dict)


def _limit_threads():
    try:
        from threadpoolctl import threadpool_limits

        return threadpool_limits(1)
    except ImportError:  # pragma: no cover
        import contextlib

        return contextlib.nullcontext()


def _sweep_job(args):
    data, s, seed = args
    Qm, Um, Qp, Up = data.subject_data(s, "train")
    with _limit_threads():
        try:
            sw = SindyStepController(random_state=seed).sweep(Qm, Um, Qp, Up)
        except IllPosedError as e:
            return s, None, e.reason
    return s, sw, None


def _fitted_summary(m, est):
    d = {"K": est.K_, "J": est.J_, "mean": est.mean_}
    if m == "optimized":
        d.update(A=est.A_, B=est.B_, gait_z=est.gait_.z,
                 gait_radius=est.gait_.spectral_radius, K_linear=est.K_linear_,
                 ci_width_K=est.ci_width_K_, ci_width_J=est.ci_width_J_)
    if m == "sindy":
        d.update(coef_K=est.coef_K_, coef_J=est.coef_J_, feature_names_K=est.feature_names_K_,
                 feature_names_J=est.feature_names_J_, n_terms=est.n_terms_,
                 condition=est.condition_, n_kept_K=len(est.keep_K_), n_kept_J=len(est.keep_J_))
    return d


def _subject_job(args):
    data, s, thresholds, n_boot, seed = args
    with _limit_threads():
        Qm, Um, Qp, Up = data.subject_data(s, "train")
        fitted, status, timings = fit_methods(Qm, Um, Qp, Up, sindy_thresholds=thresholds,
                                              n_bootstrap=n_boot, random_state=seed)
        Qt, Ut, Qtp, Utp = data.subject_data(s, "test")
        t = time.perf_counter()
        errors, falls = evaluate_subject(fitted, Qt, Ut, Qtp, Utp)
        timings["evaluation"] = time.perf_counter() - t
    idx = np.nonzero((data.subject == s) & data.test)[0]
    return SubjectResult(
        subject=s,
        fitted={m: _fitted_summary(m, e) for m, e in fitted.items()},
        status=status,
        errors=errors,
        falls=falls,
        test_index=idx,
        timings=timings,
    )


def run_study(data: SynthData, *, workers: int | None = None, progress: bool = False,
              n_bootstrap: int = 1000, seed: int = 0, sindy_thresholds=None) -> StudyResult:
    """Identify every subject with the three methods and evaluate them on the held-out steps.

    SINDY thresholds: per subject at the knee of the held-out error of a sweep (validation part
    of the training steps), then the logarithmic mean over subjects is used for all (Table 2),
    unless ``sindy_thresholds`` = (tK (2,), tJ (3,)) is given."""
    t0 = time.perf_counter()
    S = data.n_subjects
    workers = min(S, os.cpu_count() or 1) if workers is None else max(1, workers)
    per_subject = []
    if sindy_thresholds is None:
        sw = _run_jobs(_sweep_job, [(data, s, seed) for s in range(S)], workers, progress,
                       "SINDY threshold sweep")
        knees_K = [r[1]["knee_K"] for r in sw if r[1] is not None]
        knees_J = [r[1]["knee_J"] for r in sw if r[1] is not None]
        for s, r, reason in sw:
            per_subject.append({"subject": s, "knee_K": None if r is None else r["knee_K"],
                                "knee_J": None if r is None else r["knee_J"],
                                "status": "ok" if r is not None else f"ill-posed: {reason}",
                                "grid": None if r is None else r["grid"],
                                "err_K": None if r is None else r["err_K"],
                                "err_J": None if r is None else r["err_J"]})
        if knees_K:
            tK = np.exp(np.mean(np.log(knees_K), axis=0))
            tJ = np.exp(np.mean(np.log(knees_J), axis=0))
        else:
            tK, tJ = np.ones(2), np.ones(3)
    else:
        tK, tJ = (np.asarray(t, float) for t in sindy_thresholds)
    t1 = time.perf_counter()
    jobs = [(data, s, (tK, tJ), n_bootstrap, seed) for s in range(S)]
    results = _run_jobs(_subject_job, jobs, workers, progress, "identify + evaluate")
    t2 = time.perf_counter()
    st = statistics(results)
    ke = k_errors(results, data.truth.get("K"))
    t3 = time.perf_counter()
    return StudyResult(
        results=results,
        stats=st,
        k_errors=ke,
        thresholds={"K": tK, "J": tJ, "per_subject": per_subject},
        data=data,
        timings={"sweep": t1 - t0, "fit_evaluate": t2 - t1, "statistics": t3 - t2,
                 "total": t3 - t0},
    )


__all__ = ["METHODS", "StudyResult", "run_study"]
