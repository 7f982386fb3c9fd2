"""The solver options an identification runs with by default (:func:`identification_backend`).

IPOPT stops at its acceptable level: an overall scaled error below 1e-4 for 15 consecutive
iterations while the objective changes by less than 1e-5 per iteration (its ``tol`` of 1e-8
still ends solves that get there first). The identification's last stage otherwise crawls: its
dual infeasibility stalls near 5e-6 while the gains move by hundredths of their standard errors.
Measured on 10-s synthetic trials (``bench/identify.py`` compares the two): F1's perturbed start
stopped at IPOPT's 3,000-iteration limit, its gains within 0.02 standard errors of their final
values from iteration 300; the 1.6-m/s informed start stopped after 238 iterations instead of
1,850, every gain within 0.12 standard errors of the 1,850-iteration answer and the RMS 0.25 %
higher.
"""

from __future__ import annotations

from backends import Backend, get_backend

__all__ = ["IDENTIFICATION_IPOPT_OPTIONS", "identification_backend"]

IDENTIFICATION_IPOPT_OPTIONS = {"acceptable_tol": 1e-4, "acceptable_iter": 15,
                                "acceptable_obj_change_tol": 1e-5}
"""IPOPT options of :func:`identification_backend` (on top of the backend's defaults)."""


def identification_backend(backend: str | Backend = "ipopt", **options) -> Backend:
    """The backend an identification solves its stages and itself with.

    A name is built with ``options``, and ``"ipopt"`` also with
    :data:`IDENTIFICATION_IPOPT_OPTIONS` (``options`` override them); a
    :class:`~backends.Backend` object is used as given (``get_backend("ipopt")`` solves every
    stage to IPOPT's ``tol``, as pinid did before).
    """
    if isinstance(backend, str) and backend.strip().lower() == "ipopt":
        options = {**IDENTIFICATION_IPOPT_OPTIONS, **options}
    return get_backend(backend, **options)
