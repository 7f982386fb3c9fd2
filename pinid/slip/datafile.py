"""Checks of a SLIP data file's arrays (:meth:`pinid.slip.synth.SynthData.load`).

A file from anyone may hold anything; every array is checked for dtype, shape, finite values
and plausible ranges before a study runs on it, so a bad file fails at once with the array's
name instead of minutes later (or never, with a silently wrong table).
"""

from __future__ import annotations

import numpy as np

from ..errors import PinidError
from ..io.jsonfile import parse_json
from .errors import SlipInputError

ARRAYS = ("subject", "z_minus", "z_plus", "test", "l0", "mass", "meta_json")
MIN_TRAIN_PAIRS = 10
"""Fewest training step pairs per subject: J (3 × 5) and K (2 × 5) by least squares about the
mean need more pairs than their 6 columns (the mean and five states)."""
LEG_LENGTH_RANGE_M = (0.25, 1.5)
MASS_RANGE_KG = (20.0, 300.0)


def _check_array(name: str, value: np.ndarray, kinds: str, shape: tuple) -> None:
    if value.dtype.kind not in kinds:
        what = {"iu": "integers", "b": "booleans", "fiu": "numbers"}[kinds]
        raise SlipInputError(name, what, f"dtype {value.dtype}")
    if value.shape != shape:
        raise SlipInputError(name, f"shape {shape}", value.shape)
    if kinds == "fiu" and not np.all(np.isfinite(value)):
        raise SlipInputError(name, "finite values", "NaN or inf")


def check_arrays(d: dict) -> None:
    """Raise :class:`SlipInputError` unless the arrays of a data file fit together."""
    n = d["subject"].shape[0] if d["subject"].ndim else 0
    count = d["l0"].shape[0] if d["l0"].ndim else 0
    if n == 0 or count == 0:
        raise SlipInputError("data file", "at least one subject and one step pair",
                             f"{n} pairs, {count} subjects")
    _check_array("subject", d["subject"], "iu", (n,))
    for k, kinds, shape in (("z_minus", "fiu", (n, 5)), ("z_plus", "fiu", (n, 5)),
                            ("test", "b", (n,)), ("l0", "fiu", (count,)),
                            ("mass", "fiu", (count,))):
        _check_array(k, d[k], kinds, shape)
    for k, (low, high), unit in (("l0", LEG_LENGTH_RANGE_M, "m"), ("mass", MASS_RANGE_KG, "kg")):
        bad = (d[k] < low) | (d[k] > high)
        if np.any(bad):
            raise SlipInputError(k, f"{low:g} to {high:g} {unit}", float(d[k][bad][0]))
    subject = d["subject"]
    if subject.min() < 0 or subject.max() >= count:
        raise SlipInputError("subject", f"indices in [0, {count})",
                             (int(subject.min()), int(subject.max())))
    for s in range(count):
        train = int(np.sum((subject == s) & ~d["test"]))
        held_out = int(np.sum((subject == s) & d["test"]))
        if train < MIN_TRAIN_PAIRS or held_out < 1:
            raise SlipInputError("subject", f"at least {MIN_TRAIN_PAIRS} training and 1 "
                                 f"held-out pair per subject", f"subject {s}: {train} and "
                                 f"{held_out}")
    if "truth_K" in d:
        for k, shape in (("K", (count, 2, 5)), ("J", (count, 3, 5)), ("z_star", (count, 5))):
            if "truth_" + k not in d:
                raise SlipInputError("truth_" + k, "present beside truth_K", "missing")
            _check_array("truth_" + k, d["truth_" + k], "fiu", shape)


def check_meta(value: np.ndarray) -> dict:
    """The ``meta_json`` object of a data file."""
    if value.dtype.kind != "U" or value.shape != ():
        raise SlipInputError("meta_json", "one JSON string", f"dtype {value.dtype}")
    try:
        meta = parse_json(str(value), "meta_json", "meta_json")
    except PinidError as error:
        raise SlipInputError("meta_json", "a JSON object", str(error).split(": ", 1)[1]) \
            from None
    if not isinstance(meta, dict) or meta.get("format") != "pinid.slip.synth":
        raise SlipInputError("meta_json", 'an object with format "pinid.slip.synth"',
                             type(meta).__name__ if not isinstance(meta, dict)
                             else meta.get("format"))
    return meta
