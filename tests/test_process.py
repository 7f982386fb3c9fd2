"""backends.process: the allocator and BLAS settings IPOPT's first solve applies."""

import ctypes
import os
import sys

import casadi as ca
import pytest

from backends import IpoptBackend
from backends import problems as P
from backends.process import reuse_freed_memory, set_blas_threads


def _openblas_threads() -> int:
    path = os.path.join(os.path.dirname(ca.__file__), "libcasadi-tp-openblas.so")
    return int(ctypes.CDLL(path).openblas_get_num_threads())


def test_ipopt_solves_with_one_blas_thread_and_the_same_optimum():
    problem = P.hs071()
    result = IpoptBackend(tol=1e-10, blas_threads=1).solve(problem.nlp)
    assert result.converged
    assert result.objective == pytest.approx(problem.f_star, rel=1e-7)
    assert _openblas_threads() == 1


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt only")
def test_freed_memory_is_kept_on_linux():
    assert reuse_freed_memory() is True
    assert reuse_freed_memory() is True  # idempotent


@pytest.mark.parametrize("threads", [0, -1])
def test_blas_threads_below_one_are_refused(threads):
    with pytest.raises(ValueError, match="blas_threads"):
        set_blas_threads(threads)
    with pytest.raises(ValueError, match="blas_threads"):
        IpoptBackend(blas_threads=threads)


def test_blas_threads_can_be_raised_again():
    assert set_blas_threads(2) and _openblas_threads() == 2
    assert set_blas_threads(1) and _openblas_threads() == 1
