"""backends: NLP solvers behind one small interface (it knows NLPs and nothing of the
application that poses them).

>>> from backends import get_backend
>>> res = get_backend("ipopt", tol=1e-8).solve(nlp)
"""

from __future__ import annotations

from collections.abc import Callable

from .base import Backend
from .cache import shared_solvers
from .ipopt import IpoptBackend
from .nlp import NLP, InvalidNLPError
from .result import Result, Status

__all__ = [
    "NLP",
    "InvalidNLPError",
    "Result",
    "Status",
    "Backend",
    "IpoptBackend",
    "UnknownBackendError",
    "get_backend",
    "available_backends",
    "register_backend",
    "shared_solvers",
]

_REGISTRY: dict[str, Callable[..., Backend]] = {"ipopt": IpoptBackend}


class UnknownBackendError(ValueError):
    def __init__(self, name):
        self.name = name
        super().__init__(
            f"unknown backend {name!r}; known backends: {', '.join(available_backends())}"
        )


def register_backend(name: str, factory: Callable[..., Backend]) -> None:
    """Register a backend factory under ``name`` (used by get_backend)."""
    _REGISTRY[name] = factory


def available_backends() -> list[str]:
    return sorted(_REGISTRY)


def get_backend(name_or_backend: str | Backend, **options) -> Backend:
    """A backend by registered name (constructed with ``options``) or the object itself."""
    if isinstance(name_or_backend, Backend):
        if options:
            raise TypeError("options cannot be applied to an already constructed backend")
        return name_or_backend
    if not isinstance(name_or_backend, str):
        raise UnknownBackendError(name_or_backend)
    key = name_or_backend.strip().lower().replace("_", "-")
    if key not in _REGISTRY:
        raise UnknownBackendError(name_or_backend)
    return _REGISTRY[key](**options)


def _sqp_osqp(**options) -> Backend:
    # Imported on first use: OSQP and scipy.sparse cost about a second to import.
    from .sqp import SqpOsqpBackend

    return SqpOsqpBackend(**options)


register_backend("sqp-osqp", _sqp_osqp)


def _fatrop(**options) -> Backend:
    from .fatrop import FatropBackend

    return FatropBackend(**options)


register_backend("fatrop", _fatrop)
