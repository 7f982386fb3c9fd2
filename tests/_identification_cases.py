"""Synthetic identification cases shared by the slow identification tests."""

from pinid import table1_participant
from pinid.gains import GAIN_NAMES, Gains, unrecovered_gains
from pinid.identification import expected_standard_errors
from pinid.model import GaitModel
from pinid.synthetic import TRUE_GAINS, make_synthetic_trial

F1 = table1_participant("F1")
"""Table 1's first participant."""

WRONG = [Gains(*(TRUE_GAINS.to_array() * factors)) for factors in (
    (1.5, 0.5, 1.5, 0.7, 0.7, 1.4), (0.5, 1.5, 0.7, 1.4, 1.5, 0.7), (1.4, 1.4, 0.6, 0.6, 1.3, 1.3))]
"""Three starts 30–50 % off the true gains (P1, P2 at ±40–50 %)."""


def synthetic_trial(participant):
    """(model, 10-s trial at 1.2 m/s with 0.5° noise, seed 1, torque knots every 5 nodes) for
    ``participant``."""
    model = GaitModel.from_participant(participant)
    made = make_synthetic_trial(model, participant, 1.2, 10.0, TRUE_GAINS, noise_deg=0.5,
                                seed=1, torque_knot_interval=5)
    return model, made.trial


def relative_errors(gains) -> dict[str, float]:
    """(identified − true) / true for each gain."""
    truth = TRUE_GAINS.to_dict()
    return {n: (gains[n] - truth[n]) / truth[n] for n in GAIN_NAMES}


def assert_recovered(result, trial, model) -> None:
    """What a recovered trial means at 0.5° noise: the best start's P1, P2 within 2 %, R² ≥ 0.99,
    and every PD gain not on a bound within three standard errors of the truth — the errors
    expected at the truth for the trial's noise (:func:`~pinid.identification.
    expected_standard_errors`), 10–50 % of the PD gains on a 10-s trial, so a fixed percentage
    would either fail the noise or pass a poor minimum. Not the start's own errors: those scale
    with its RMS and its local curvature, and on the 1.6-m/s trial they passed a poor minimum
    (RMS 1.16°, Kd_knee 13 expected errors off) and failed a good one (RMS 0.45°)."""
    best = result.best
    assert best is not None, [s.message for s in result.starts]
    errors = relative_errors(best.gains)
    truth = TRUE_GAINS.to_dict()
    expected = expected_standard_errors(trial, model)
    print(f"RMS {best.rms_deg:.3f}°, {best.iterations} it",
          {n: f"{100 * e:+.1f} %" for n, e in errors.items()}, "expected SE",
          {n: f"{100 * e / abs(truth[n]):.1f} %" for n, e in expected.items()})
    assert not unrecovered_gains(best.gains, expected, truth), errors
    assert best.r2 >= 0.99
