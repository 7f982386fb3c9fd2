"""Typed errors raised by pinid for bad input.

Every error that a user can cause names the offending field and the accepted range, so that the
CLI can print it in one line.
"""

from __future__ import annotations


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
        super().__init__(text)


class ParticipantError(InputError):
    """Invalid participant description (height, mass, segment lengths, Table-1 name)."""


class TrialFormatError(InputError):
    """A trial file is missing columns, has NaN, non-increasing time or misplaced events."""


def check_number(
    field: str,
    value: object,
    low: float,
    high: float,
    unit: str = "",
    error: type[InputError] = InputError,
) -> float:
    """Return ``value`` as a float if it is finite and within [low, high], else raise ``error``."""
    expected = f"{low:g} to {high:g}{' ' + unit if unit else ''}"
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise error(field, f"{value!r} is not a number", expected) from None
    if number != number or number in (float("inf"), float("-inf")):
        raise error(field, f"{value!r} is not finite", expected)
    if not low <= number <= high:
        raise error(field, f"{number:g} is out of range", expected)
    return number
