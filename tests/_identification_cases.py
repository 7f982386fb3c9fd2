"""Synthetic identification cases shared by the slow identification tests."""

from pinid import Participant, table1_participant, write_urdf
from pinid.controller import GAIN_NAMES, Gains
from pinid.model import GaitModel
from pinid.synthetic import TRUE_GAINS, make_synthetic_trial

PARTICIPANTS = {"S1": Participant(1.80, 75.0, "S1", "male"), "F1": table1_participant("F1")}
"""S1: a generic 1.80 m, 75 kg man; F1: Table 1's first participant."""

WRONG = [Gains(*(TRUE_GAINS.to_array() * factors)) for factors in (
    (1.5, 0.5, 1.5, 0.7, 0.7, 1.4), (0.5, 1.5, 0.7, 1.4, 1.5, 0.7), (1.4, 1.4, 0.6, 0.6, 1.3, 1.3))]
"""Three starts 30–50 % off the true gains (P1, P2 at ±40–50 %)."""


def synthetic_trial(participant, folder, torque_knot_interval):
    """(model, 10-s trial at 1.2 m/s with 0.5° noise, seed 1) for ``participant``."""
    model = GaitModel.from_urdf(write_urdf(participant, folder / f"{participant.name}.urdf"))
    made = make_synthetic_trial(model, participant, 1.2, 10.0, TRUE_GAINS, noise_deg=0.5,
                                seed=1, torque_knot_interval=torque_knot_interval)
    return model, made.trial


def relative_errors(gains) -> dict[str, float]:
    """(identified − true) / true for each gain."""
    truth = TRUE_GAINS.to_dict()
    return {n: (gains[n] - truth[n]) / truth[n] for n in GAIN_NAMES}
