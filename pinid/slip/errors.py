"""Typed errors of the SLIP step-to-step pipeline."""

from __future__ import annotations

from ..errors import PinidError


class SlipError(PinidError):
    """Base class of every error raised by :mod:`pinid.slip`."""


class SlipInputError(SlipError, ValueError):
    """An input is malformed or outside its admissible range.

    The message names the field and the expected range, e.g.
    ``SlipInputError("alpha", "in (0, pi/2) rad", 2.0)``.
    """

    def __init__(self, field: str, expected: str, got: object = None):
        self.field = field
        self.expected = expected
        self.got = got
        msg = f"{field}: expected {expected}"
        if got is not None:
            msg += f", got {got!r}"
        super().__init__(msg)


class IllPosedError(SlipError):
    """A method cannot be fitted on a subject's data (rank deficiency, no periodic gait...)."""

    def __init__(self, method: str, reason: str):
        self.method = method
        self.reason = reason
        super().__init__(f"{method}: ill-posed: {reason}")


class NoGaitError(SlipError):
    """No periodic gait (VLO fixed point) was found for the requested inputs."""
