"""pinid — identify how people control their walking.

Participant → URDF (Winter anthropometry) → GaitModel (Pinocchio dynamics through CasADi) →
trial → collocation identification on an NLP backend → result, replay::

    import pinid

    participant = pinid.table1_participant("F1")
    model = pinid.GaitModel.from_participant(participant)
    trial = pinid.load_trial("f1.json")
    result = pinid.identify(trial, starts=4)
    result.save("result.json")
    pinid.replay_html(result, "result.html", trial=trial)  # or pinid.replay.serve(...)

``import pinid`` loads only the first stage (anthropometry, URDF, errors). Every other name
below is imported on first use (PEP 562), so the compiled bridge, CasADi, meshcat and the NLP
backends load only when they are needed. ``pinid.replay`` is the replay module
(:func:`~pinid.replay.replay_html`, :func:`~pinid.replay.serve`, …); ``pinid.replay_html``
is its most used function.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .anthropometry import TABLE1, Participant, SegmentParameters, table1_participant
from .errors import InputError, ParticipantError, PinidError
from .urdf import urdf_string, write_table1_urdfs, write_urdf

if TYPE_CHECKING:
    from . import replay
    from .contact import ContactParameters
    from .identification import IdentificationResult, identify
    from .model import GaitModel
    from .replay import replay_html
    from .trial import Trial, load_trial, save_trial

_LAZY: dict[str, str] = {
    "ContactParameters": "pinid.contact",
    "GaitModel": "pinid.model",
    "IdentificationResult": "pinid.identification",
    "Trial": "pinid.trial",
    "identify": "pinid.identification",
    "load_trial": "pinid.trial",
    "replay_html": "pinid.replay",
    "save_trial": "pinid.trial",
}
"""Public name → the module that defines it, imported on first access."""
_LAZY_MODULES = ("replay",)

__all__ = [
    "TABLE1",
    "ContactParameters",
    "GaitModel",
    "IdentificationResult",
    "InputError",
    "Participant",
    "ParticipantError",
    "PinidError",
    "SegmentParameters",
    "Trial",
    "identify",
    "load_trial",
    "replay",
    "replay_html",
    "save_trial",
    "table1_participant",
    "urdf_string",
    "write_table1_urdfs",
    "write_urdf",
]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name in _LAZY_MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later accesses skip __getattr__
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
