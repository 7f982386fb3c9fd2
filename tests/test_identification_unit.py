"""Identification bookkeeping: metrics, best / similar best, result file, errors (fast)."""

import json

import numpy as np
import pytest

from backends import UnknownBackendError, get_backend
from pinid.controller import GAIN_NAMES, Gains
from pinid.errors import InputError
from pinid.identification import IdentificationResult, StartResult, fit_metrics, identify
from pinid.swing_path import default_swing_path


def _start(seed, status, rms, p1=0.7):
    gains = Gains(P1=p1).to_dict()
    return StartResult(seed, status, rms**2, gains, gains, rms, 0.99, 50, 1.0, "msg",
                       q=np.zeros((3, 9)), grf=np.zeros((3, 8)),
                       gain_standard_errors={n: (None if n == "Kd_knee" else 0.01)
                                             for n in GAIN_NAMES})


def test_fit_metrics():
    rng = np.random.default_rng(0)
    measured = np.sin(np.linspace(0, 10, 200))[:, None] * np.ones((1, 6))
    r2, rms, per_joint = fit_metrics(measured, measured)
    assert r2 == 1.0 and rms == 0.0 and set(per_joint) == {"r_hip", "r_knee", "r_ankle",
                                                           "l_hip", "l_knee", "l_ankle"}
    noisy = measured + rng.normal(0, np.radians(1.0), measured.shape)
    r2, rms, _ = fit_metrics(noisy, measured)
    assert rms == pytest.approx(1.0, rel=0.1) and 0.99 < r2 < 1.0


def test_best_excludes_unconverged_and_similar_best_within_5_percent(tmp_path):
    starts = [_start(1, "converged", 0.50, 0.70), _start(2, "iteration_limit", 0.10),
              _start(3, "converged", 0.52, 0.72), _start(4, "converged", 0.60),
              _start(5, "failed", float("nan"))]
    result = IdentificationResult("ipopt", "t", starts, {"gains": Gains().to_dict()},
                                  default_swing_path(), np.linspace(0, 0.04, 3))
    assert result.best.seed == 1  # the iteration-limited start is never counted as converged
    assert [s.seed for s in result.similar_best] == [1, 3]
    std = result.gain_std_percent()
    assert std["P1"] == pytest.approx(100 * np.std([0.70, 0.72], ddof=1) / 0.71)
    data = json.loads(result.save(tmp_path / "r.json").read_text())
    assert set(data["best"]["gains"]) == set(GAIN_NAMES)
    for key in ("r2", "rms_deg", "status", "iterations", "wall_time_s", "trajectory"):
        assert key in data["best"]
    assert data["similar_best"]["count"] == 2 and len(data["starts"]) == 5
    assert {"seed", "status", "objective", "gains", "rms_deg", "iterations",
            "wall_time_s"} <= set(data["starts"][1])
    assert data["best"]["gain_standard_errors"]["P1"] == 0.01
    assert data["best"]["gain_standard_errors"]["Kd_knee"] is None  # on its bound
    assert data["truth"]["gains"]["P1"] == 0.7 and data["format"] == "pinid-identification-result"


def test_no_converged_start_has_no_best():
    result = IdentificationResult("ipopt", "t", [_start(1, "iteration_limit", 0.1)], {},
                                  default_swing_path(), np.zeros(3))
    assert result.best is None and result.to_dict()["best"] is None


def test_unknown_backend_lists_known_ones():
    with pytest.raises(UnknownBackendError, match="ipopt") as info:
        get_backend("snopt")
    assert "sqp-osqp" in str(info.value)


def test_bad_arguments(tmp_path):
    with pytest.raises(InputError, match="starts"):
        identify(None, starts=0)


def test_printed_gains_carry_their_standard_errors(capsys):
    from pinid.identification import format_identification

    result = IdentificationResult("ipopt", "t", [_start(1, "converged", 0.5)],
                                  {"gains": Gains().to_dict()}, default_swing_path(),
                                  np.zeros(3))
    lines = {line.split()[0]: line for line in format_identification(result).splitlines()[1:]}
    assert "± 0.01" in lines["P1"] and "error  +0.00 %" in lines["P1"]
    assert "± on bound" in lines["Kd_knee"]
