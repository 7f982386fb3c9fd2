"""SLIP step-to-step controller identification (Schmitthenner & Martin 2021).

Normalised bipedal SLIP (:mod:`.model`), periodic gaits and Jacobians (:mod:`.gait`), synthetic
walkers with a known controller (:mod:`.synth`), the three identification methods
(:mod:`.methods`), the paper's evaluation (:mod:`.evaluation`), the whole study
(:mod:`.pipeline`), tables/figures/JSON (:mod:`.report`) and the command line (:mod:`.cli`).
"""

from .cli import add_slip_parser, run_demo
from .errors import IllPosedError, NoGaitError, SlipError, SlipInputError
from .evaluation import METHODS, evaluate_subject, scaled_mad_outliers, statistics, summary
from .gait import (
    PeriodicGait,
    fixed_point,
    jacobians,
    periodic_gait_near,
    reference_gait,
    state_jacobian,
    table1_gait,
)
from .methods import LinearStepController, OptimizedStepController, SindyStepController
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
from .pipeline import StudyResult, run_study
from .report import write_report
from .synth import SynthConfig, SynthData, synthesize

__all__ = [
    "EXTENDED_NAMES",
    "FALL_REASONS",
    "INPUT_NAMES",
    "METHODS",
    "STATE_NAMES",
    "IllPosedError",
    "LinearStepController",
    "NoGaitError",
    "OptimizedStepController",
    "PeriodicGait",
    "SindyStepController",
    "SlipError",
    "SlipInputError",
    "SlipUnits",
    "StepResult",
    "StudyResult",
    "SynthConfig",
    "SynthData",
    "add_slip_parser",
    "energy",
    "evaluate_subject",
    "fixed_point",
    "jacobians",
    "periodic_gait_near",
    "reference_gait",
    "run_demo",
    "run_study",
    "scaled_mad_outliers",
    "state_jacobian",
    "statistics",
    "step",
    "summary",
    "synthesize",
    "table1_gait",
    "vlo_map",
    "write_report",
]
