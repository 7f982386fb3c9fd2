"""Process-wide settings of the libraries IPOPT factorises with (glibc's allocator, the
OpenBLAS that ships in the casadi wheel).

MUMPS allocates its factorisation workspace anew at every factorisation (several per IPOPT
iteration when IPOPT corrects the inertia). glibc serves blocks that large with ``mmap`` and
gives them back with ``munmap``, so every factorisation pays for zero-filling fresh pages in
the kernel: on large NLPs most of MUMPS's CPU time can be system time, and keeping freed
memory in the heap makes the linear solves markedly faster. casadi's OpenBLAS starts one
thread per core; on few cores the extra threads mostly spin in the kernel and take a core
from whatever else runs, for example another solve in parallel. Limiting them is not the
default: the thread count changes MUMPS's rounding, and an NLP whose iterates pass between two
local solutions may then end in the other one. Keeping freed memory changes no iterate.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
import threading

__all__ = ["reuse_freed_memory", "set_blas_threads"]

_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
KEPT_FREE_BYTES = 1 << 30
"""Free memory at the top of the heap that glibc keeps before it returns any (1 GiB)."""

_lock = threading.Lock()
_memory_kept = False
_blas_threads: int | None = None


def reuse_freed_memory() -> bool:
    """Have glibc serve large blocks from the heap and keep up to :data:`KEPT_FREE_BYTES`
    freed, so a block freed by one factorisation is reused by the next without new page
    faults. Process-wide and lasting; a no-op (False) without glibc."""
    global _memory_kept
    with _lock:
        if _memory_kept:
            return True
        if not sys.platform.startswith("linux"):
            return False
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            mallopt = libc.mallopt
        except (OSError, AttributeError):
            return False
        mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
        if not (mallopt(_M_MMAP_MAX, 0) and mallopt(_M_TRIM_THRESHOLD, KEPT_FREE_BYTES)):
            return False
        _memory_kept = True
        return True


def set_blas_threads(threads: int) -> bool:
    """Limit the OpenBLAS bundled with casadi (which MUMPS calls) to ``threads`` threads.
    Process-wide; numpy's own BLAS is not touched. False if that library is not found."""
    if int(threads) < 1:
        raise ValueError(f"blas_threads must be at least 1, got {threads!r}")
    global _blas_threads
    with _lock:
        if _blas_threads == int(threads):
            return True
        import casadi

        path = os.path.join(os.path.dirname(casadi.__file__), "libcasadi-tp-openblas.so")
        try:
            library = ctypes.CDLL(path)
            library.openblas_set_num_threads.argtypes = [ctypes.c_int]
            library.openblas_set_num_threads(int(threads))
        except (OSError, AttributeError):
            return False
        _blas_threads = int(threads)
        return True
