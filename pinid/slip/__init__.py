"""SLIP step-to-step identification (Schmitthenner & Martin 2021)."""

from .errors import IllPosedError, NoGaitError, SlipError, SlipInputError
from .gait import (
    PeriodicGait,
    fixed_point,
    jacobians,
    periodic_gait_near,
    reference_gait,
    state_jacobian,
    table1_gait,
)
from .model import (
    EXTENDED_NAMES,
    FALL_REASONS,
    INPUT_NAMES,
    STATE_NAMES,
    SlipUnits,
    StepResult,
    energy,
    step,
    vlo_map,
)

__all__ = [
    "EXTENDED_NAMES",
    "FALL_REASONS",
    "INPUT_NAMES",
    "STATE_NAMES",
    "IllPosedError",
    "NoGaitError",
    "PeriodicGait",
    "SlipError",
    "SlipInputError",
    "SlipUnits",
    "StepResult",
    "energy",
    "fixed_point",
    "jacobians",
    "periodic_gait_near",
    "reference_gait",
    "state_jacobian",
    "step",
    "table1_gait",
    "vlo_map",
]
