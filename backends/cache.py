"""Built solvers shared between NLPs of the same structure, within one process.

Building a solver (expanding the graph, generating the exact Hessian) costs as much as many
iterations, and a multi-start solves NLPs that differ only in their starting point. Two NLPs
share a built solver when :func:`structure_key` says their f, g (and residuals) graphs are the
same expression; bounds, ``x0`` and ``p_value`` are passed at each call, so they may differ.

The key costs far less than a build. A built solver of a large NLP with the derivatives of the
flattened graph is a file of gigabytes that takes about as long to save and load as to build,
so solvers are shared in memory only, not cached on disk. With node-by-node derivatives
(:mod:`backends.separable`) a build is quick once the node functions are compiled (those are
cached on disk, :mod:`backends.compiled`).
"""

from __future__ import annotations

import hashlib
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

import casadi as ca

from .nlp import NLP

__all__ = ["SolverCache", "structure_key", "shared_solvers"]

_KEYS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def structure_key(nlp: NLP) -> str | None:
    """A digest of ``nlp``'s expression graphs (x, p → f, g, residuals), independent of its
    bounds, start and parameter values; computed once per NLP. None when the graph cannot be
    serialised (e.g. it calls a Python callback): such an NLP shares no solver."""
    if nlp not in _KEYS:
        inputs = [nlp.x] + ([nlp.p] if nlp.p is not None else [])
        outputs = [nlp.f, nlp.g] + ([nlp.residuals] if nlp.residuals is not None else [])
        try:
            text = ca.Function("structure", inputs, outputs).serialize()
        except RuntimeError:
            _KEYS[nlp] = None
        else:
            digest = hashlib.sha256(text.encode())
            digest.update(repr((nlp.symbolic_type.__name__, nlp.stage_sizes)).encode())
            _KEYS[nlp] = digest.hexdigest()
    return _KEYS[nlp]


class SolverCache:
    """A least-recently-used store of built solvers, at most ``max_entries`` of them.

    ``max_entries`` bounds memory: the IPOPT solver of a large NLP can hold gigabytes, but a
    solver built with other options for the same structure borrows its graph and derivatives
    and holds little more (the default, 6, holds three structures with two option sets each).
    0 disables sharing.
    """

    def __init__(self, max_entries: int = 6):
        if max_entries < 0:
            raise ValueError(f"max_entries must be >= 0, got {max_entries}")
        self.max_entries = int(max_entries)
        self._solvers: OrderedDict[Hashable, Any] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """The solver stored under ``key``, else ``build()``'s (stored, evicting the oldest)."""
        with self._lock:
            if key in self._solvers:
                self._solvers.move_to_end(key)
                self.hits += 1
                return self._solvers[key]
        solver = build()
        with self._lock:
            self.misses += 1
            if self.max_entries:
                self._solvers[key] = solver
                while len(self._solvers) > self.max_entries:
                    self._solvers.popitem(last=False)
        return solver

    def find(self, match: Callable[[Hashable], bool]) -> Any | None:
        """The most recently used solver whose key satisfies ``match``, else None (neither
        a hit nor a miss)."""
        with self._lock:
            for key in reversed(self._solvers):
                if match(key):
                    return self._solvers[key]
        return None

    def clear(self) -> None:
        with self._lock:
            self._solvers.clear()

    def __len__(self) -> int:
        return len(self._solvers)


shared_solvers = SolverCache()
"""The process's shared store (every backend instance, including copies sent to worker
processes, looks here first). ``shared_solvers.clear()`` frees the memory;
``shared_solvers.max_entries = 0`` turns sharing off."""
