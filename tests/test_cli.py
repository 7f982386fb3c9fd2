import subprocess
import sys

import pinocchio as pin
import pytest


def run(*args, cwd=None):
    """Run the installed ``pinid`` CLI (from a neutral folder, so the source tree is not used)."""
    return subprocess.run([sys.executable, "-P", "-m", "pinid.cli", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_urdf_command(tmp_path):
    out = run("urdf", "--height", "1.80", "--mass", "75", "-o", "s.urdf", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    model = pin.buildModelFromUrdf(str(tmp_path / "s.urdf"))
    assert pin.computeTotalMass(model) == pytest.approx(75.0, abs=1e-9)


@pytest.mark.parametrize(
    "args, field",
    [
        (["--height", "0", "--mass", "75"], "height_m"),
        (["--height", "-1.7", "--mass", "75"], "height_m"),
        (["--height", "nan", "--mass", "75"], "height_m"),
        (["--height", "3.0", "--mass", "75"], "height_m"),
        (["--height", "1.7", "--mass", "5"], "mass_kg"),
        (["--height", "1.7", "--mass", "70", "--thigh-m", "-0.4"], "segment_lengths_m.thigh"),
        (["--participant", "Q3"], "name"),
    ],
)
def test_bad_input_is_one_line_and_nonzero(tmp_path, args, field):
    target = tmp_path / "bad.urdf"
    out = run("urdf", *args, "-o", str(target), cwd=tmp_path)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], out.stderr
    assert not target.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize("command", [["identify", "trial.json"], ["synth", "--participant", "F1"]])
def test_unknown_backend_is_one_line_listing_the_known_ones(tmp_path, command):
    out = run(*command, "--backend", "snopt", "-o", "out.json", cwd=tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "snopt" in lines[0] and "ipopt, sqp-osqp" in lines[0], out.stderr
    assert not list(tmp_path.iterdir())


def test_demo_exits_nonzero_and_says_so_when_the_truth_is_not_recovered(monkeypatch, capsys,
                                                                         tmp_path):
    """``pinid demo`` judges its own identification (a failed demo must not exit 0)."""
    from types import SimpleNamespace

    import pinid.cli.demo as demo
    import pinid.identification as identification
    from pinid.synthetic import TRUE_GAINS

    expected = {n: 0.1 * abs(v) for n, v in TRUE_GAINS.to_dict().items()}
    monkeypatch.setattr(identification, "expected_standard_errors", lambda *a, **k: expected)
    near = SimpleNamespace(best=SimpleNamespace(gains=TRUE_GAINS.to_dict()))
    off = SimpleNamespace(best=SimpleNamespace(gains={**TRUE_GAINS.to_dict(), "P2": 0.95}))
    trial = SimpleNamespace(truth={"noise_deg": 0.5, "gains": TRUE_GAINS.to_dict()})
    assert demo._recovery(near, trial, None) == []
    assert demo._recovery(off, trial, None) == ["P2"]
    assert demo._recovery(SimpleNamespace(best=None), trial, None) is None
    printed = capsys.readouterr().out
    assert "truth recovered" in printed and printed.count("truth NOT recovered") == 2
    for recovered, code in ((True, 0), (False, 1)):
        monkeypatch.setattr(demo, "run_demo", lambda out_dir, r=recovered: {"recovered": r})
        assert demo.run(SimpleNamespace(out_dir=str(tmp_path / "demo"))) == code
