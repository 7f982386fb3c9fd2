"""pinid — identify how people control their walking.

Participant → URDF (Winter anthropometry) → GaitModel (Pinocchio dynamics through CasADi) →
trial → collocation identification on an NLP backend → result, replay.
"""

from .anthropometry import TABLE1, Participant, SegmentParameters, table1_participant
from .errors import InputError, ParticipantError, PinidError
from .urdf import urdf_string, write_table1_urdfs, write_urdf

__all__ = [
    "TABLE1",
    "InputError",
    "Participant",
    "ParticipantError",
    "PinidError",
    "SegmentParameters",
    "table1_participant",
    "urdf_string",
    "write_table1_urdfs",
    "write_urdf",
]
__version__ = "0.1.0"
