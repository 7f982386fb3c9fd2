"""SLIP step-to-step controller identification (Schmitthenner & Martin 2021).

Normalised bipedal SLIP (:mod:`.model`), periodic gaits and Jacobians (:mod:`.gait`), synthetic
walkers with a known controller (:mod:`.synth`), the three identification methods
(:mod:`.methods`), the paper's evaluation (:mod:`.evaluation`), the whole study
(:mod:`.pipeline`), tables/figures/JSON (:mod:`.report`) and a small study (:mod:`.demo`).
The command line is :mod:`pinid.cli.slip`. Lower-level functions live in their modules.
"""

from .demo import run_demo
from .errors import IllPosedError, NoGaitError, SlipError, SlipInputError
from .methods import LinearStepController, OptimizedStepController, SindyStepController
from .pipeline import StudyResult, run_study
from .report import write_report
from .synth import SynthConfig, SynthData, synthesize

__all__ = [
    "IllPosedError",
    "LinearStepController",
    "NoGaitError",
    "OptimizedStepController",
    "SindyStepController",
    "SlipError",
    "SlipInputError",
    "StudyResult",
    "SynthConfig",
    "SynthData",
    "run_demo",
    "run_study",
    "synthesize",
    "write_report",
]
