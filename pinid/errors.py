"""Typed errors raised by pinid for bad input.

Every error that a user can cause names the offending field (or file) and the accepted range, so
that the CLI can print it in one line.
"""

from __future__ import annotations

import math

import numpy as np


class PinidError(Exception):
    """Base class of all errors raised deliberately by pinid."""


class InputError(PinidError, ValueError):
    """A value given by the user is missing, malformed or outside its accepted range.

    Attributes
    ----------
    field:
        Name of the offending field (e.g. ``"height_m"``).
    expected:
        Human-readable description of what is accepted (e.g. ``"0.5 to 2.5 m"``).
    """

    def __init__(self, field: str, message: str, expected: str | None = None):
        self.field = field
        self.expected = expected
        text = f"{field}: {message}"
        if expected:
            text += f" (expected {expected})"
        super().__init__(" ".join(text.split()))  # one line, whatever the message holds


class ParticipantError(InputError):
    """Invalid participant description (height, mass, segment lengths, Table-1 name)."""


class TrialFormatError(InputError):
    """A trial file is missing columns, has NaN, non-increasing time or misplaced events."""


class PathError(InputError):
    """A file or folder given by the user cannot be read or written as asked."""


class UsageError(InputError):
    """Command-line options that cannot be parsed or that contradict each other."""


def is_number(value: object) -> bool:
    """True for an int or float (Python or NumPy); False for bool, str and everything else."""
    if isinstance(value, bool | np.bool_ | str | bytes):
        return False
    return isinstance(value, int | float | np.integer | np.floating)


def check_number(
    field: str,
    value: object,
    low: float,
    high: float,
    unit: str = "",
    error: type[InputError] = InputError,
) -> float:
    """Return ``value`` as a float if it is a finite number within [low, high], else raise.

    Strings (even ``"1.8"``) and booleans are not numbers here: a file that holds them is wrong.
    """
    expected = f"{low:g} to {high:g}{' ' + unit if unit else ''}"
    if not is_number(value):
        raise error(field, f"{_short(value)} is not a number", expected)
    number = float(value)  # type: ignore[arg-type]
    if not math.isfinite(number):
        raise error(field, f"{number!r} is not finite", expected)
    if not low <= number <= high:
        raise error(field, f"{number:g} is out of range", expected)
    return number


def check_integer(field: str, value: object, low: int, high: int,
                  error: type[InputError] = InputError) -> int:
    """Return ``value`` as an int if it is an integer within [low, high], else raise ``error``."""
    expected = f"an integer from {low} to {high}"
    if not isinstance(value, int | np.integer) or isinstance(value, bool | np.bool_):
        raise error(field, f"{_short(value)} is not an integer", expected)
    if not low <= value <= high:
        raise error(field, f"{value} is out of range", expected)
    return int(value)


def _short(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
