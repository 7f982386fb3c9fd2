"""The backend an identification solves its stages and itself with
(:func:`identification_backend`), and the opt-in early stop at IPOPT's acceptable level.

The identification's last stage often crawls: its dual infeasibility stalls near 5e-6 while
the gains move by hundredths of their standard errors, until IPOPT's iteration limit.
:data:`ACCEPTABLE_STOP` ends it at IPOPT's acceptable level instead. Measured on 10-s synthetic
trials (``bench/identify.py``; ``bench/basins.py``): S1's informed start took 300 s and 430
iterations instead of 1,439 s and 3,227 (ending at the limit), every gain within 0.10 standard
errors of the longer solve and the RMS 0.06 % higher. It is not the default because on the
0.8-m/s trial it stopped before Kp_knee reached its bound: Kd_knee ended 146 % above the truth
(4.0 expected standard errors) instead of 56 %, at the same RMS, and the trial was no longer
recovered.
"""

from __future__ import annotations

from backends import Backend, get_backend

__all__ = ["ACCEPTABLE_STOP", "identification_backend"]

ACCEPTABLE_STOP = {"acceptable_tol": 1e-4, "acceptable_iter": 15,
                   "acceptable_obj_change_tol": 1e-5}
"""IPOPT options of the early stop: an overall scaled error below 1e-4 for 15 consecutive
iterations while the objective changes by less than 1e-5 per iteration."""


def identification_backend(backend: str | Backend = "ipopt", acceptable_stop: bool = False,
                           **options) -> Backend:
    """The backend an identification solves its stages and itself with.

    A name is built with ``options``; with ``acceptable_stop``, IPOPT also gets
    :data:`ACCEPTABLE_STOP` (``options`` override it). A :class:`~backends.Backend` object is
    used as given.
    """
    if acceptable_stop:
        if not (isinstance(backend, str) and backend.strip().lower() == "ipopt"):
            raise ValueError("acceptable_stop is an IPOPT option; pass backend='ipopt'")
        options = {**ACCEPTABLE_STOP, **options}
    return get_backend(backend, **options)
