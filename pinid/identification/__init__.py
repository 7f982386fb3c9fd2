"""Indirect identification of the foot-placement controller (gait paper 2.4, S3–S4).

Find the gains P = [P1, P2, Kp_hip, Kd_hip, Kp_knee, Kd_knee] and the open-loop torques that make
the closed-loop model reproduce a trial's six leg joint angles: backward-Euler collocation
(:mod:`pinid.closed_loop`) with a least-squares objective of named residual terms
(:mod:`.objective`), solved from K seeded starts on any NLP backend (:mod:`.multistart`).

- :class:`Formulation` (:mod:`.formulation`): what is solved — torque knots, contact-phase
  constraints, objective weights, tracked coordinates, gain bounds.
- :class:`StartStrategy` (:mod:`.start`): how each start is prepared — the staged start.
- :class:`IdentificationResult` (:mod:`.result`): the starts, the best one, the result file.
- :mod:`.uncertainty`: linearised standard errors of the gains.
- :mod:`.diagnostics`: gains on their bounds, the fit per joint, the data's noise level.

pinid's formulation departs from the paper's in two ways (each can be switched back):

- open-loop torques piecewise linear with knots every 5 nodes (0.1 s) instead of free at every
  node: with one torque per node the fit follows the measurement noise and biases the PD gains;
- the model's contact phases follow the trial's gait events (vertical load above the detection
  threshold at stance nodes, below it in swing): without them, starts from the data land in
  minima where the swing foot touches down early or late.
"""

from __future__ import annotations

import importlib

_EXPORTS: dict[str, tuple[str, ...]] = {
    "backend": ("ACCEPTABLE_STOP", "identification_backend"),
    "formulation": ("FIRST_SEED", "LEG_ROWS", "Formulation"),
    "objective": ("TORQUE", "TORQUE_RATE", "TRACKING", "tracking_objective"),
    "problem": ("check_trial", "closed_loop_problem", "resolve_swing_path", "trial_swing_path"),
    "start": ("StartStrategy", "draw_gains", "identification_problem", "initial_guess",
              "lowpass", "staged_start"),
    "multistart": ("START_SPREAD", "STARTS_FROM", "identify", "perturbed_gains", "solve_start",
                   "start_gains"),
    "informed": ("InformedStart", "informed_gains"),
    "diagnostics": ("BOUND_TOLERANCE", "NOISE_FACTOR", "fit_note", "gains_on_bound",
                    "joint_rms_deg", "noise_level_deg"),
    "result": ("RESULT_FORMAT", "RESULT_VERSION", "SIMILAR_BEST_TOLERANCE",
               "IdentificationResult", "StartResult", "fit_metrics", "format_identification"),
    "uncertainty": ("expected_standard_errors", "gain_standard_errors",
                    "least_squares_covariance"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    # PEP 562: a submodule loads on first use, so reading a Formulation's defaults (the
    # command line does) does not load the model's dynamics.
    if name not in _MODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_MODULE_OF[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

