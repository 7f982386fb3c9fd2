"""Measured walking: the committed excerpt of processed Moore (2015) treadmill walking
(``tests/data``, MIT licence, see its LICENSE file) imported through the shipped map, and the
default identification's fit on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pinid.io.table import load_table_map, read_table_trial

DATA = Path(__file__).resolve().parent / "data"
TABLE = DATA / "moore2013_unpertpost_5-25s.csv"
EVENTS = DATA / "moore2013_unpertpost_5-25s_events.csv"
MAP = Path(__file__).resolve().parent.parent / "examples" / "maps" / "vu_moore2013.toml"


def window(start_s: float, duration_s: float = 10.0):
    return read_table_trial(TABLE, load_table_map(MAP), EVENTS, start_s, duration_s).trial


def test_the_excerpt_imports_as_human_walking():
    """Signs and zeros of the shipped map: heel strike with the knee near extension and the
    ankle near neutral, push-off plantarflexion after toe-off, swing knee flexion ~60°."""
    trial = window(5.0)
    assert trial.unmeasured == ("trunk",)
    assert np.mean(trial.belt_speed_mps) == pytest.approx(0.8, abs=0.01)
    t = trial.time_s
    for side in ("r", "l"):
        hip, knee, ankle = (np.degrees(trial.column(f"{side}_{j}")) for j in
                            ("hip", "knee", "ankle"))
        events = trial.events[side]
        strikes = np.searchsorted(t, events.heel_strike_s)
        assert np.all(np.abs(ankle[strikes]) < 10) and np.all(knee[strikes] < 10)
        assert 50 < np.max(knee) < 75
        for toe_off in events.toe_off_s:
            after = (t >= toe_off) & (t <= toe_off + 0.15)
            assert 10 < np.max(ankle[after]) < 30
        assert 25 < np.ptp(hip) < 45


@pytest.mark.slow
def test_the_default_identification_fits_measured_walking():
    """One 10-s window of the excerpt, pinid's default identification from its first
    (informed) start: the paper's gain bounds, released to the wide ones for the gains the
    measured swing holds on them. R² ≥ 0.97 overall and ≥ 0.93 on every joint (the gait
    paper's fits of measured walking: R² 0.964–0.993); the released gains lie below the
    paper's lower bounds. More starts can only lower the best RMS."""
    import pinid
    from pinid.gains import PAPER_GAIN_BOUNDS

    result = pinid.identify(window(5.0), starts=1, seed=0)
    best = result.best
    assert best is not None and best.status == "converged", [s.status for s in result.starts]
    print(best.r2, best.r2_per_joint, best.gains)
    assert best.r2 >= 0.97
    assert best.gains["Kp_knee"] < PAPER_GAIN_BOUNDS["Kp_knee"][0], best.gains
    assert min(best.r2_per_joint.values()) >= 0.93, best.r2_per_joint
