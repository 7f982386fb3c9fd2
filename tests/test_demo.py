"""``pinid demo`` runs end to end (slow: a few minutes on 2 cores).

Its 6-s S1 trial is also where the informed start (:mod:`pinid.identification.informed`) is
checked on data whose gains are known: the least-squares foot-placement estimate lands near the
truth, and the swing PD fit, which 0.5° noise leaves without information, takes the fallback.
"""

import json
import subprocess
import sys

import pytest

from pinid.gains import unrecovered_gains
from pinid.identification import expected_standard_errors
from pinid.model import GaitModel
from pinid.trial import load_trial


@pytest.mark.slow
def test_demo_writes_every_output(tmp_path):
    out = subprocess.run([sys.executable, "-P", "-m", "pinid.cli", "demo", "--out-dir", "demo"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    folder = tmp_path / "demo"
    for name in ("S1.urdf", "trial.json", "result.json", "replay.html"):
        assert (folder / name).stat().st_size > 0, name
    result = json.loads((folder / "result.json").read_text())
    assert len(result["starts"]) == 2 and result["truth"]["gains"]["P1"] == 0.7
    assert result["starts_from"] == "informed"
    informed = result["informed"]
    for name, tolerance in (("P1", 0.15), ("P2", 0.10)):
        truth_value = result["truth"]["gains"][name]
        assert abs(informed["gains"][name] - truth_value) <= tolerance * truth_value, informed
    assert informed["foot_placement"]["steps"] >= 8
    assert informed["foot_placement"]["residual_rms_m"] < 0.03
    assert informed["pd_fallback"] == ["hip", "knee"]
    best, truth = result["best"], result["truth"]["gains"]
    assert best is not None and best["status"] == "converged", result["starts"]
    # recovered: P1, P2 within 2 %, each PD gain within three standard errors of the truth
    # (those expected at the truth for the trial's 0.5° noise) or on a bound
    trial = load_trial(folder / "trial.json")
    expected = expected_standard_errors(trial, GaitModel.from_urdf(folder / "S1.urdf"))
    assert not unrecovered_gains(best["gains"], expected, truth), (best["gains"], expected, truth)
    assert "truth recovered" in out.stdout and "SLIP" in out.stdout
    assert (folder / "slip" / "slip_report" / "identified.json").exists()
