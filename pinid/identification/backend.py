"""The backend an identification solves its stages and itself with
(:func:`identification_backend`): by default IPOPT, stopped at its acceptable level and
polished from there.

The identification's last stage often crawls: its dual infeasibility stalls near 5e-6 while
the gains move by hundredths of their standard errors, at IPOPT's smallest barrier parameter,
until IPOPT's iteration limit. ``acceptable_stop`` ends each solve at IPOPT's acceptable level
(:data:`ACCEPTABLE_STOP`) and then polishes it to IPOPT's ``tol``, warm-started from there; the
polish borrows the first solver's derivatives (``backends.ipopt``), so it costs its iterations
only.

The polish matters: the early stop alone can end before a gain reaches the bound it sits on
at the full solve's answer, with the other gains still far from it; the polish reaches that
answer in few iterations. With it the identification ends where one solve to ``tol`` ends, in
a fraction of the iterations. ``bench/identify.py`` and ``bench/basins.py`` measure it.
"""

from __future__ import annotations

from backends import Backend, get_backend

from ..closed_loop import IPOPT_OPTIONS, check_closed_loop_backend

__all__ = ["ACCEPTABLE_STOP", "POLISH_MAX_ITERATIONS", "identification_backend"]

POLISH_MAX_ITERATIONS = 500
"""Iteration cap of the polish after the acceptable stop (a polish usually needs far fewer:
it starts close to the answer)."""

ACCEPTABLE_STOP = {"acceptable_tol": 1e-4, "acceptable_iter": 15,
                   "acceptable_obj_change_tol": 1e-5}
"""IPOPT options of the early stop: an overall scaled error below 1e-4 for 15 consecutive
iterations while the objective changes by less than 1e-5 per iteration."""


def identification_backend(backend: str | Backend = "ipopt", acceptable_stop: bool | None = None,
                           **options) -> Backend:
    """The backend an identification solves its stages and itself with.

    A name is built with ``options``. With ``acceptable_stop`` (default: for IPOPT), each
    solve stops at IPOPT's acceptable level (:data:`ACCEPTABLE_STOP`, which ``options``
    override) and is then polished to IPOPT's ``tol`` from there, warm-started
    (:class:`~backends.polish.PolishedBackend`, at most :data:`POLISH_MAX_ITERATIONS`
    iterations). ``acceptable_stop=False`` solves every stage to ``tol`` in one solve
    (slower). IPOPT by name gets :data:`pinid.closed_loop.IPOPT_OPTIONS` (``options``
    override them); pinid 0.1's configuration is ``acceptable_stop=False, separable=False,
    mumps_pivot_order=7``. A :class:`~backends.Backend` object is used as given.
    """
    named_ipopt = isinstance(backend, str) and backend.strip().lower() == "ipopt"
    if named_ipopt:
        options = {**IPOPT_OPTIONS, **options}
    if acceptable_stop is None:
        acceptable_stop = named_ipopt
    if not acceptable_stop:
        return check_closed_loop_backend(get_backend(backend, **options))
    if not named_ipopt:
        raise ValueError("acceptable_stop is an IPOPT option; pass backend='ipopt'")
    from backends.polish import PolishedBackend

    polish = {**options, "max_iter": min(int(options.get("max_iter", 3000)),
                                         POLISH_MAX_ITERATIONS)}
    return PolishedBackend(get_backend("ipopt", **{**ACCEPTABLE_STOP, **options}),
                           get_backend("ipopt", **polish))
