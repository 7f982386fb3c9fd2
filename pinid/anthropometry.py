"""Participants and Winter (2009, Table 4.1) segment parameters of the planar seven-link model.

All lengths in metres, masses in kilograms, inertias in kg m². Positions are in the segment's
own frame at its proximal joint with the model standing upright (x forward, z up).
"""

from __future__ import annotations

import math
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass, field

from .errors import ParticipantError, check_number

# --- Winter's table: the only place these fractions appear -----------------------------------
# segment: (mass / M, length / H, COM from proximal joint / L, radius of gyration / L)
WINTER_TABLE: dict[str, tuple[float, float, float, float]] = {
    "trunk": (0.678, 0.280, 0.626, 0.496),
    "thigh": (0.100, 0.245, 0.433, 0.323),
    "shank": (0.0465, 0.246, 0.433, 0.302),
    "foot": (0.0145, 0.152, 0.500, 0.475),
}
ANKLE_HEIGHT_PER_H = 0.039
HEEL_BEHIND_ANKLE_PER_H = 0.0333
TOE_AHEAD_OF_ANKLE_PER_H = 0.0909

HEIGHT_RANGE_M = (0.5, 2.5)
MASS_RANGE_KG = (20.0, 300.0)
LENGTH_PLAUSIBLE_RATIO = (0.6, 1.6)
"""Accepted measured length as a ratio of the Winter length predicted from height."""

SEGMENTS: tuple[str, ...] = ("trunk", "thigh", "shank", "foot")
SEXES: tuple[str, ...] = ("female", "male", "unspecified")
NAME_MAX_CHARS = 100


def check_name(field: str, name: object, error: type[ParticipantError] = ParticipantError) -> str:
    """``name`` if it is a printable, non-empty string of at most 100 characters.

    Names are data (the URDF's robot name, labels), never file names; control characters and
    surrogates would make the URDF invalid XML.
    """
    expected = f"a non-empty printable string of at most {NAME_MAX_CHARS} characters"
    if not isinstance(name, str):
        raise error(field, f"{type(name).__name__} is not a string", expected)
    if not name.strip():
        raise error(field, f"{name!r} is empty", expected)
    if len(name) > NAME_MAX_CHARS:
        raise error(field, f"has {len(name)} characters", expected)
    bad = next((c for c in name if unicodedata.category(c) in ("Cc", "Cs")
                or c in "\ufffe\uffff"), None)
    if bad is not None:
        raise error(field, f"holds the control character {bad!r}", expected)
    return name


@dataclass(frozen=True)
class Participant:
    """A participant: body height (m), mass (kg), and optionally measured segment lengths (m).

    ``segment_lengths_m`` may hold any of ``thigh``, ``shank``, ``foot`` (heel to toe) and
    ``trunk`` (hip to shoulder); each overrides the Winter height fraction of that segment.
    Raises :class:`~pinid.errors.ParticipantError` naming the field on invalid input.
    """

    height_m: float
    mass_kg: float
    name: str = "participant"
    sex: str = "unspecified"
    segment_lengths_m: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        height = check_number("height_m", self.height_m, *HEIGHT_RANGE_M, "m", ParticipantError)
        mass = check_number("mass_kg", self.mass_kg, *MASS_RANGE_KG, "kg", ParticipantError)
        object.__setattr__(self, "height_m", height)
        object.__setattr__(self, "mass_kg", mass)
        check_name("name", self.name)
        if not isinstance(self.sex, str) or self.sex not in SEXES:
            raise ParticipantError("sex", f"{self.sex!r} is unknown", ", ".join(SEXES))
        if not isinstance(self.segment_lengths_m, Mapping):
            raise ParticipantError("segment_lengths_m", f"{type(self.segment_lengths_m).__name__}"
                                   " is not an object", "segment names and lengths (m)")
        lengths = {}
        for segment, value in dict(self.segment_lengths_m).items():
            if not isinstance(segment, str) or segment not in SEGMENTS:
                raise ParticipantError(
                    "segment_lengths_m", f"unknown segment {segment!r}", ", ".join(SEGMENTS)
                )
            predicted = WINTER_TABLE[segment][1] * height
            low, high = (r * predicted for r in LENGTH_PLAUSIBLE_RATIO)
            lengths[segment] = check_number(
                f"segment_lengths_m.{segment}", value, round(low, 3), round(high, 3), "m",
                ParticipantError,
            )
        object.__setattr__(self, "segment_lengths_m", lengths)

    def to_dict(self) -> dict:
        """The participant as plain JSON data (inverse of :meth:`from_dict`)."""
        return {"name": self.name, "sex": self.sex, "height_m": self.height_m,
                "mass_kg": self.mass_kg, "segment_lengths_m": dict(self.segment_lengths_m)}

    @classmethod
    def from_dict(cls, data: dict) -> Participant:
        """A participant from :meth:`to_dict`'s layout; unknown keys are an error."""
        if not isinstance(data, dict):
            raise ParticipantError("participant", "is not an object",
                                   "height_m, mass_kg, name, sex")
        unknown = set(data) - {"name", "sex", "height_m", "mass_kg", "segment_lengths_m"}
        if unknown:
            raise ParticipantError("participant", f"has unknown fields {sorted(unknown)}",
                                   "height_m, mass_kg, name, sex, segment_lengths_m")
        lengths = data.get("segment_lengths_m")
        return cls(height_m=data.get("height_m"), mass_kg=data.get("mass_kg"),
                   name=data.get("name", "participant"), sex=data.get("sex", "unspecified"),
                   segment_lengths_m={} if lengths is None else lengths)

    def segment_length_m(self, segment: str) -> float:
        """Length of ``segment`` (measured if given, else Winter fraction of height)."""
        return self.segment_lengths_m.get(segment, WINTER_TABLE[segment][1] * self.height_m)

    @property
    def leg_length_m(self) -> float:
        """L_leg = thigh + shank + ankle height (0.530 H for Winter proportions)."""
        thigh, shank = self.segment_length_m("thigh"), self.segment_length_m("shank")
        return thigh + shank + self.foot_geometry().ankle_height_m

    def segments(self) -> dict[str, SegmentParameters]:
        """Inertial parameters of trunk, thigh, shank and foot (one leg; both legs are equal)."""
        return {name: segment_parameters(self, name) for name in SEGMENTS}

    def foot_geometry(self) -> FootGeometry:
        """Ankle height and heel/toe contact points, scaled with the foot length."""
        scale = self.segment_length_m("foot") / WINTER_TABLE["foot"][1]
        return FootGeometry(
            ankle_height_m=ANKLE_HEIGHT_PER_H * scale,
            heel_x_m=-HEEL_BEHIND_ANKLE_PER_H * scale,
            toe_x_m=TOE_AHEAD_OF_ANKLE_PER_H * scale,
        )


@dataclass(frozen=True)
class FootGeometry:
    """Foot landmarks relative to the ankle joint (m); contact points lie at z = −ankle height."""

    ankle_height_m: float
    heel_x_m: float
    toe_x_m: float

    @property
    def heel(self) -> tuple[float, float]:
        return (self.heel_x_m, -self.ankle_height_m)

    @property
    def toe(self) -> tuple[float, float]:
        return (self.toe_x_m, -self.ankle_height_m)


@dataclass(frozen=True)
class SegmentParameters:
    """Inertial parameters of one segment in its proximal-joint frame (upright posture).

    ``com_m`` is (x, z) of the centre of mass; ``pitch_inertia_kgm2`` is about the y axis
    through the COM; ``inertia_kgm2`` gives the principal (Ixx, Iyy, Izz) about the COM — a
    physically valid 3-D inertia (positive, triangle inequality) with Iyy the pitch inertia.
    """

    name: str
    mass_kg: float
    length_m: float
    com_m: tuple[float, float]
    pitch_inertia_kgm2: float
    inertia_kgm2: tuple[float, float, float]


# Out-of-plane principal moments as fractions of the pitch inertia: long segments are slender
# about their long axis; the values only need to make each inertia physically valid.
_SLENDER_AXIS_FRACTION = 0.1


def segment_parameters(participant: Participant, segment: str) -> SegmentParameters:
    """Winter parameters of ``segment`` ('trunk', 'thigh', 'shank' or 'foot') for a participant."""
    if segment not in SEGMENTS:
        raise ParticipantError("segment", f"unknown segment {segment!r}", ", ".join(SEGMENTS))
    mass_fraction, _, com_fraction, gyration_fraction = WINTER_TABLE[segment]
    length = participant.segment_length_m(segment)
    mass = mass_fraction * participant.mass_kg
    pitch = mass * (gyration_fraction * length) ** 2
    if segment == "trunk":
        com = (0.0, com_fraction * length)
        principal = (pitch, pitch, _SLENDER_AXIS_FRACTION * pitch)
    elif segment == "foot":
        foot = participant.foot_geometry()
        com = (foot.heel_x_m + com_fraction * length, -foot.ankle_height_m / 2.0)
        principal = (_SLENDER_AXIS_FRACTION * pitch, pitch, pitch)
    else:
        com = (0.0, -com_fraction * length)
        principal = (pitch, pitch, _SLENDER_AXIS_FRACTION * pitch)
    return SegmentParameters(segment, mass, length, com, pitch, principal)


BODY_QUANTITIES: tuple[str, ...] = ("length", "mass", "inertia")
BODY_FACTOR_RANGE = (0.5, 1.5)
"""Accepted factor on a segment's Winter length, mass or inertia (:func:`scaled_body`)."""


def scaled_body(participant: Participant, factors: Mapping[str, Mapping[str, float]]
                ) -> tuple[dict[str, SegmentParameters], FootGeometry]:
    """The participant's segments and foot with each segment's Winter length, mass and inertia
    multiplied by ``factors[segment][quantity]`` (missing entries: 1).

    A length factor also scales the segment's centre of mass (and, for the foot, its ankle
    height and contact points); the inertia factor scales the inertia about the COM.
    """
    if not isinstance(factors, Mapping):
        raise ParticipantError("body_factors", f"{type(factors).__name__} is not an object",
                               "segment names and their length, mass, inertia factors")
    unknown = sorted(set(factors) - set(SEGMENTS), key=str)
    if unknown:
        raise ParticipantError("body_factors", f"unknown segment {unknown[0]!r}",
                               ", ".join(SEGMENTS))
    scaled: dict[str, SegmentParameters] = {}
    foot = participant.foot_geometry()
    for name, nominal in participant.segments().items():
        given = factors.get(name, {})
        if not isinstance(given, Mapping) or set(given) - set(BODY_QUANTITIES):
            raise ParticipantError(f"body_factors.{name}", f"{given!r} is not an object of "
                                   "factors", ", ".join(BODY_QUANTITIES))
        length, mass, inertia = (check_number(f"body_factors.{name}.{quantity}",
                                              given.get(quantity, 1.0), *BODY_FACTOR_RANGE, "",
                                              ParticipantError)
                                 for quantity in BODY_QUANTITIES)
        scaled[name] = SegmentParameters(
            name, nominal.mass_kg * mass, nominal.length_m * length,
            (nominal.com_m[0] * length, nominal.com_m[1] * length),
            nominal.pitch_inertia_kgm2 * inertia,
            tuple(i * inertia for i in nominal.inertia_kgm2))  # type: ignore[arg-type]
        if name == "foot":
            foot = FootGeometry(foot.ankle_height_m * length, foot.heel_x_m * length,
                                foot.toe_x_m * length)
    return scaled, foot


# --- Table 1 of the gait paper (Wang & van den Bogert) ----------------------------------------
_TABLE1_ROWS: tuple[tuple[str, str, float, float], ...] = (
    ("F1", "female", 1.72, 64.5),
    ("F2", "female", 1.62, 54.0),
    ("F3", "female", 1.70, 58.0),
    ("F4", "female", 1.69, 56.2),
    ("M1", "male", 1.57, 74.9),
    ("M2", "male", 1.69, 67.0),
    ("M3", "male", 1.73, 71.2),
    ("M4", "male", 1.77, 86.8),
    ("M5", "male", 1.77, 92.0),
)
TABLE1: dict[str, Participant] = {
    name: Participant(height_m=height, mass_kg=mass, name=name, sex=sex)
    for name, sex, height, mass in _TABLE1_ROWS
}
"""The nine participants of Table 1 of the gait paper, by name (F1–F4, M1–M5)."""


def table1_participant(name: str) -> Participant:
    """Participant ``name`` of Table 1 (F1–F4, M1–M5); typed error for an unknown name."""
    try:
        return TABLE1[name]
    except KeyError:
        raise ParticipantError("name", f"{name!r} is not in Table 1", ", ".join(TABLE1)) from None


def winter_leg_length_m(height_m: float) -> float:
    """Leg length 0.530 H of the Winter proportions (m)."""
    fraction = WINTER_TABLE["thigh"][1] + WINTER_TABLE["shank"][1] + ANKLE_HEIGHT_PER_H
    return fraction * height_m


def check_inertia(principal: tuple[float, float, float]) -> bool:
    """True if principal moments are positive and satisfy the triangle inequality."""
    a, b, c = principal
    return min(principal) > 0 and a + b >= c and b + c >= a and a + c >= b and not any(
        math.isnan(x) for x in principal
    )
