"""Range checks of the commands' integer options, made before any work starts."""

from __future__ import annotations

from ..errors import UsageError, check_integer

SEED_RANGE = (0, 2**32 - 1)
"""Random seeds: NumPy's ``SeedSequence`` takes non-negative integers."""
MAX_WORKERS = 256


def check_seed(seed: int, flag: str = "--seed") -> int:
    """A seed NumPy accepts (non-negative, below 2³²)."""
    return check_integer(flag, seed, *SEED_RANGE, UsageError)


def check_workers(workers: int | None, flag: str = "--workers") -> int | None:
    """A process count from 1 to 256 (None: the command's default)."""
    if workers is None:
        return None
    return check_integer(flag, workers, 1, MAX_WORKERS, UsageError)


def check_count(flag: str, value: int, low: int, high: int) -> int:
    """An integer option within [low, high]."""
    return check_integer(flag, value, low, high, UsageError)
