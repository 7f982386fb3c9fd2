"""The backend an identification solves its stages and itself with
(:func:`identification_backend`), and the opt-in early stop with a polish.

The identification's last stage often crawls: its dual infeasibility stalls near 5e-6 while
the gains move by hundredths of their standard errors, at IPOPT's smallest barrier parameter,
until IPOPT's iteration limit. ``acceptable_stop`` ends each solve at IPOPT's acceptable level
(:data:`ACCEPTABLE_STOP`) and then polishes it to IPOPT's ``tol``, warm-started from there.

Measured on 10-s synthetic trials, informed start, seed 1 (2 cores shared with a CI run):
S1's last stage took 3,000 iterations and 1,299 s to end at IPOPT's limit cold, and 203 + 13
iterations, 222 s, to converge at the polish (``tol`` 1e-8), RMS 0.4426° against 0.4427°. On
the 0.8-m/s trial the early stop alone stopped before Kp_knee reached its bound (Kd_knee 146 %
above the truth instead of 56 %: the trial not recovered); the polish took 19 iterations to
the full solve's answer (Kp_knee on its bound, Kd_knee +55.6 %, RMS 0.4464°). Not yet the
default: not measured on more trials and starts (``bench/basins.py --acceptable-stop``).
"""

from __future__ import annotations

from backends import Backend, get_backend

__all__ = ["ACCEPTABLE_STOP", "POLISH_MAX_ITERATIONS", "identification_backend"]

POLISH_MAX_ITERATIONS = 500
"""Iteration cap of the polish after the acceptable stop (measured: 13 and 19 iterations)."""

ACCEPTABLE_STOP = {"acceptable_tol": 1e-4, "acceptable_iter": 15,
                   "acceptable_obj_change_tol": 1e-5}
"""IPOPT options of the early stop: an overall scaled error below 1e-4 for 15 consecutive
iterations while the objective changes by less than 1e-5 per iteration."""


def identification_backend(backend: str | Backend = "ipopt", acceptable_stop: bool = False,
                           **options) -> Backend:
    """The backend an identification solves its stages and itself with.

    A name is built with ``options``. With ``acceptable_stop``, each solve stops at IPOPT's
    acceptable level (:data:`ACCEPTABLE_STOP`, which ``options`` override) and is then polished
    to IPOPT's ``tol`` from there, warm-started (:class:`~backends.polish.PolishedBackend`, at
    most :data:`POLISH_MAX_ITERATIONS` iterations). A :class:`~backends.Backend` object is used
    as given.
    """
    if not acceptable_stop:
        return get_backend(backend, **options)
    if not (isinstance(backend, str) and backend.strip().lower() == "ipopt"):
        raise ValueError("acceptable_stop is an IPOPT option; pass backend='ipopt'")
    from backends.polish import PolishedBackend

    polish = {**options, "max_iter": min(int(options.get("max_iter", 3000)),
                                         POLISH_MAX_ITERATIONS)}
    return PolishedBackend(get_backend("ipopt", **{**ACCEPTABLE_STOP, **options}),
                           get_backend("ipopt", **polish))
