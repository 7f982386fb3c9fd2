"""pinid writes only the files the user names: ``synth``, ``identify`` and ``replay --html``
leave the temporary folder, the home folder and the working folder as they were, but for
their outputs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import pinid

REPO = Path(__file__).resolve().parent.parent
PINID_HOME = str(Path(pinid.__file__).resolve().parents[1])
"""Where the pinid under test lives (the installed copy, or a source tree that holds the built
bridge): subprocesses import the same one."""


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.slow
def test_synth_identify_replay_write_only_their_outputs(tmp_path):
    """About 4 minutes on a busy 2-core machine (the 2-s synthetic trial's periodic gait
    takes most of it); one identification start."""
    tmp, home, work = (tmp_path / name for name in ("tmp", "home", "work"))
    for folder in (tmp, home, work):
        folder.mkdir()
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "PYTHONPATH": PINID_HOME,
           "TMPDIR": str(tmp), "HOME": str(home), "PYTHONWARNINGS": "ignore"}
    commands = [
        ["synth", "--participant", "F1", "--duration", "2", "-o", "trial.json"],
        ["identify", "trial.json", "--starts", "1", "-o", "result.json"],
        ["replay", "result.json", "--html", "replay.html"],
    ]
    for command in commands:
        done = subprocess.run([sys.executable, "-P", "-m", "pinid.cli", *command], cwd=work,
                              env=env, capture_output=True, text=True, timeout=1200)
        assert done.returncode == 0, f"pinid {command[0]}: {done.stderr[-2000:]}"
        assert _files(tmp) == [], f"pinid {command[0]} left {_files(tmp)} in TMPDIR"
        assert _files(home) == [], f"pinid {command[0]} wrote {_files(home)} in HOME"
    assert _files(work) == ["replay.html", "result.json", "trial.json"]
    assert (work / "replay.html").stat().st_size > 100_000
