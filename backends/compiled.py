"""Small SX Functions compiled to C once and kept on disk.

CasADi's SX virtual machine interprets each instruction; the same function generated as C and
compiled with ``gcc -O1`` runs about an order of magnitude faster, for a compile of seconds per
function. Compiling the *flattened* graph of a whole NLP is impractical (its C file grows with
the number of nodes, and gcc takes far longer on it than the solve would), so only per-node
functions are compiled.

A compiled function is stored under a digest of its serialized graph and CasADi's version
(so a changed model, grid step or pinid release gets its own), in :func:`cache_dir`. It is
written under a temporary name and renamed, so processes compiling the same function at once
do not read a partial file. Without a C compiler the SX function is used as it is.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca

__all__ = ["cache_dir", "compiled", "compiled_all", "compiler"]

COMPILE_FLAGS = ("-O1", "-shared", "-fPIC")


def cache_dir() -> Path:
    """``$BACKENDS_CACHE_DIR``, else ``$XDG_CACHE_HOME/pinid-backends`` (``~/.cache``)."""
    explicit = os.environ.get("BACKENDS_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "pinid-backends"


def compiler() -> str | None:
    """The C compiler used (``$CC``, else gcc or cc on the path), or None."""
    for candidate in (os.environ.get("CC"), "gcc", "cc"):
        if candidate and shutil.which(candidate):
            return candidate
    return None


def compiled(function: ca.Function) -> ca.Function:
    """``function`` (an SX Function) as compiled C, from the disk cache or compiled now; the
    function itself if there is no compiler or compiling fails (with a warning)."""
    return compiled_all([function])[0]


def compiled_all(functions: list[ca.Function]) -> list[ca.Function]:
    """:func:`compiled` of each; the compilers run side by side (one per core). CasADi is
    called from this thread only (generating the C and loading the libraries)."""
    cc = compiler()
    if cc is None:
        return list(functions)
    folder = cache_dir()
    jobs, results = [], list(functions)
    with tempfile.TemporaryDirectory() as work:
        for index, function in enumerate(functions):
            digest = hashlib.sha256(function.serialize().encode())
            digest.update(f"{ca.__version__} {cc} {' '.join(COMPILE_FLAGS)}".encode())
            name = f"node_{digest.hexdigest()[:24]}"
            library = folder / f"{name}.so"
            if not library.exists():
                inputs = function.sx_in()
                generator = ca.CodeGenerator(f"{name}.c")
                generator.add(ca.Function(name, inputs, function.call(inputs)))
                jobs.append((index, generator.generate(work + os.sep), library))
            results[index] = (name, library)
        with ThreadPoolExecutor(max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
            failures = dict(pool.map(lambda job: (job[0], _compile(cc, job[1], job[2])), jobs))
    for index, function in enumerate(functions):
        if failures.get(index):
            warnings.warn(f"compiling {function.name()} failed, evaluating it interpreted: "
                          f"{failures[index]}", RuntimeWarning, stacklevel=3)
            results[index] = function
        else:
            name, library = results[index]
            results[index] = ca.external(name, str(library))
    return results


def _compile(cc: str, source: str, library: Path) -> str | None:
    """Compile ``source`` into ``library`` (a temporary name, then renamed); the error, or None."""
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=library.parent) as work:
            partial = Path(work) / library.name
            subprocess.run([cc, *COMPILE_FLAGS, source, "-o", str(partial), "-lm"],
                           check=True, capture_output=True, text=True)
            os.replace(partial, library)
    except subprocess.CalledProcessError as exc:
        return exc.stderr.strip() or str(exc)
    except OSError as exc:
        return str(exc)
    return None
