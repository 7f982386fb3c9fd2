"""What the identification solves: :class:`Formulation`, the single source of its defaults.

The objective (gait paper 2.4, S3–S4) is ``tracking_weight`` · mean squared error of the tracked
coordinates (deg; pelvis in cm) + ``torque_weight`` · mean squared open-loop torque (N² m²) +
``torque_rate_weight`` · mean squared open-loop torque rate ((kN m/s)²), subject to the
closed-loop collocation of :mod:`pinid.closed_loop`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ..conventions import COORDINATES, LEG_JOINTS
from ..errors import InputError
from ..events import CONTACT_THRESHOLD_BW
from ..gains import GAIN_BOUNDS, GAIN_NAMES, PAPER_GAIN_BOUNDS, WIDE_GAIN_BOUNDS
from ..settings import known_fields, setting

LEG_ROWS: tuple[int, ...] = tuple(COORDINATES.index(name) for name in LEG_JOINTS)
"""Rows of the six leg joint angles in q."""


CONTACT_ROWS: tuple[str, ...] = ("all", "agreeing")

FIRST_SEED: int = 1
"""The seed of an identification's first start unless one is given (its starts use ``seed,
seed + 1, …``): the one default of :func:`~pinid.identification.identify` and ``pinid identify
--seed``, kept here because the command line reads it without loading the identification."""


def _range_error(name: str, value, expected: str) -> InputError:
    return InputError(name, f"{value} is out of range", expected)


@dataclass(frozen=True)
class Formulation:
    """The identification NLP: its unknowns, constraints and objective weights.

    Defaults are pinid's formulation; :meth:`paper` is the gait paper's (one torque per node,
    no contact constraints, the paper's gain bounds). With a free torque
    per node the fit follows the angle noise and biases the PD gains; knots every 5 nodes
    (0.1 s at 50 Hz, the default of :class:`~pinid.synthetic.SyntheticSettings` too, so
    synthetic truths lie in the identified model class) cannot; further knots on both sides
    of each toe-off and heel strike (``torque_knots_at_phase_changes``) let the torques change
    slope where the contacts change. The contact constraints make the identified motion touch
    down when the data does. The torque-rate prior is 0 because knotted torques cannot follow
    the noise anyway; 0.1 suits per-node torques.
    """

    torque_knot_interval: int | None = setting(5,
        "open-loop torques piecewise linear with knots this many nodes apart (5 = 0.1 s "
        "at 50 Hz; 1 or None = one per node, as the paper)")
    torque_knots_at_phase_changes: bool = setting(True,
        "with knotted torques, knots also on both sides of every toe-off and heel strike, "
        "so the torques may change slope where the contacts change (the informed start then "
        "finds the truth's basin; the gains' standard errors grow up to 2.4x)")
    contact_margin_bw: float | None = setting(0.0,
        "margin (body weights) by which each leg's vertical model load stays above the "
        "contact threshold at the trial's stance nodes and below it in swing; None: "
        "no contact constraints (the paper's problem)")
    contact_rows: str = setting("all",
        "where the contact constraints hold: 'all' nodes, or only the nodes where the "
        "open-loop fit of stage 0 already has the trial's phase ('agreeing'; measured data, "
        "whose feet the model's heel and toe points do not match everywhere)")
    contact_threshold_bw: float = setting(CONTACT_THRESHOLD_BW,
        "vertical load (body weights) separating contact from swing, as in the event "
        "detection")
    tracking_weight: float = setting(0.99,
        "weight of the mean squared tracking error (deg², pelvis cm²)")
    torque_weight: float = setting(0.01 * 1e-4,
        "weight of the mean squared open-loop torque (N² m²)")
    torque_rate_weight: float = setting(0.0,
        "weight of the mean squared open-loop torque rate ((kN m/s)²)")
    tracked: tuple[int, ...] = setting(LEG_ROWS,
        "rows of q whose measured values are tracked (the six leg joint angles)")
    gain_bounds: dict[str, tuple[float, float]] = setting(
        text="bounds of each gain (its units); gains not named keep pinid.gains.GAIN_BOUNDS",
        factory=lambda: dict(GAIN_BOUNDS))
    released_gain_bounds: dict[str, tuple[float, float]] | None = setting(
        text="bounds the gains are released to when the solution within gain_bounds holds a "
        "gain on one of them: the identification is solved again from that solution within "
        "these (a continuation). The paper's bounds keep a wrong start's first solve in the "
        "truth's basin; the released ones let a measured swing knee, nearly passive, go below "
        "the paper's lower ends. A range narrower than gain_bounds' keeps gain_bounds' ends; "
        "default pinid.gains.WIDE_GAIN_BOUNDS (PD gains down to 1); None: no release",
        factory=lambda: dict(WIDE_GAIN_BOUNDS))

    def __post_init__(self) -> None:
        if self.torque_knot_interval is not None and not 1 <= self.torque_knot_interval <= 50:
            raise _range_error("torque_knot_interval", self.torque_knot_interval,
                               "1 to 50 nodes, or None")
        if self.contact_margin_bw is not None and not 0 <= self.contact_margin_bw <= 0.04:
            raise _range_error("contact_margin_bw", self.contact_margin_bw,
                               "0 to 0.04 body weights, or None")
        if self.contact_rows not in CONTACT_ROWS:
            raise InputError("contact_rows", f"{self.contact_rows!r} is unknown",
                             " or ".join(CONTACT_ROWS))
        if not 0 < self.contact_threshold_bw <= 0.5:
            raise _range_error("contact_threshold_bw", self.contact_threshold_bw,
                               "0 to 0.5 body weights")
        if not 0 < self.tracking_weight <= 1e6:
            raise _range_error("tracking_weight", self.tracking_weight, "0 to 1e6")
        for name in ("torque_rate_weight", "torque_weight"):
            if not 0 <= getattr(self, name) <= 1e6:
                raise _range_error(name, getattr(self, name), "0 to 1e6")
        tracked = tuple(int(row) for row in self.tracked)
        if not tracked or len(set(tracked)) != len(tracked) or not all(
                0 <= row < len(COORDINATES) for row in tracked):
            raise InputError("tracked", f"{self.tracked} is not a set of rows of q",
                             f"distinct rows 0 to {len(COORDINATES) - 1}")
        object.__setattr__(self, "tracked", tracked)
        object.__setattr__(self, "gain_bounds", _gain_bounds(self.gain_bounds))
        if self.released_gain_bounds is not None:
            released = _gain_bounds(self.released_gain_bounds, "released_gain_bounds")
            object.__setattr__(self, "released_gain_bounds", {  # never narrower than before
                name: (min(low, self.gain_bounds[name][0]), max(high, self.gain_bounds[name][1]))
                for name, (low, high) in released.items()})

    @property
    def final_gain_bounds(self) -> dict[str, tuple[float, float]]:
        """The bounds the identified gains finally lie within: the released ones where set
        (a gain on one of them is held there), else ``gain_bounds``."""
        return self.released_gain_bounds or self.gain_bounds

    @classmethod
    def paper(cls) -> Formulation:
        """The gait paper's problem: a free torque per node, no contact constraints, the
        paper's gain bounds (:data:`pinid.gains.PAPER_GAIN_BOUNDS`)."""
        return cls(torque_knot_interval=None, contact_margin_bw=None,
                   gain_bounds=dict(PAPER_GAIN_BOUNDS), released_gain_bounds=None)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Formulation:
        """A formulation from :meth:`to_dict`'s fields (other keys are ignored)."""
        return cls(**known_fields(cls, data))


def _gain_bounds(given, field: str = "gain_bounds") -> dict[str, tuple[float, float]]:
    unknown = sorted(set(given) - set(GAIN_NAMES))
    if unknown:
        raise InputError(field, f"names unknown gains {', '.join(unknown)}",
                         ", ".join(GAIN_NAMES))
    bounds = {**GAIN_BOUNDS, **{n: (float(b[0]), float(b[1])) for n, b in given.items()}}
    for name, (low, high) in bounds.items():
        if not low < high:
            raise InputError(f"{field}.{name}", f"({low}, {high}) is empty",
                             "lower < upper")
    return {name: bounds[name] for name in GAIN_NAMES}
