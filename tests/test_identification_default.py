"""pinid's default identification formulation on a synthetic S1 trial (slow; run by .ci/run).

10 s at 1.2 m/s, 0.5° noise; knotted open-loop torques, contact-phase rows, a fixed-gain stage
before the gains are freed; one start 30–50 % off the truth (9 min on the expanded SX graph).

Measured: P1 −0.4…−0.5 %, P2 +0.2…+0.3 %, Kp/Kd hip +1.4…−6.3 % / −3.4…−4.4 %, Kp/Kd knee
−8.3…−14.2 % / −9.1…−16.7 %, RMS 0.462–0.465° (noise 0.50°); with IPOPT on the expanded graph
−0.5 %, +0.3 %, −6.3 %/−4.4 %, −14.2 %/−16.7 % (Kd on its bound), RMS 0.462°, 1664 iterations.
The ranges are two machines and two evaluation orders of the same NLP: the knee gains are
loosely pinned by the data (standard errors at the truth 25.4 % and 13.7 %), so rounding moves
the solver along them. Asserted: P1, P2 within 2 %, hip gains within 10 %, knee gains within
25 %, every gain not on a bound within three of its standard errors. F1 (best of three
starts) is in ``test_identification.py``.
"""

import pytest
from _identification_cases import (
    PARTICIPANTS,
    WRONG,
    assert_recovered,
    synthetic_trial,
)

from pinid.identification import identify

pytestmark = pytest.mark.slow


def test_default_formulation_recovers_gains_from_a_wrong_start(tmp_path):
    model, trial = synthetic_trial(PARTICIPANTS["S1"], tmp_path, 5)
    result = identify(trial, starts=1, seed=1, model=model, initial_gains=WRONG[:1])
    assert_recovered(result)
