"""pinid's top-level API: lazy names (PEP 562), and what ``import pinid`` loads."""

from __future__ import annotations

import json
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
HEAVY_MODULES = ("meshcat", "matplotlib", "casadi", "pinocchio", "pinid._bridge", "pinid.bridge",
                 "pinid.model", "pinid.identification", "pinid.replay", "backends", "dask",
                 "scipy", "tqdm")
"""Modules ``import pinid`` must not load: they are what makes the later stages slow."""


def _python(code: str) -> str:
    """Run ``code`` in a fresh interpreter on this repository; its stdout."""
    env = {**os.environ, "PYTHONPATH": PINID_HOME}
    done = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                          env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_import_pinid_loads_no_heavy_module():
    out = _python("import json, sys, pinid; "
                  f"print(json.dumps([m for m in {HEAVY_MODULES!r} if m in sys.modules]))")
    assert json.loads(out) == []


def test_lazy_names_work_in_a_fresh_interpreter():
    """``pinid.GaitModel.from_participant`` loads the bridge on first use, and only then."""
    out = _python(
        "import json, sys, pinid\n"
        "before = 'pinid._bridge' in sys.modules\n"
        "model = pinid.GaitModel.from_participant(pinid.table1_participant('F1'))\n"
        "print(json.dumps([before, 'pinid._bridge' in sys.modules, model.leg_length_m,\n"
        "                  'meshcat' in sys.modules]))")
    before, after, leg_length_m, meshcat = json.loads(out)
    assert (before, after, meshcat) == (False, True, False)
    assert leg_length_m == pytest.approx(pinid.table1_participant("F1").leg_length_m, rel=1e-9)


def test_every_public_name_resolves_to_its_module():
    from pinid import identification, model, replay, trial

    assert pinid.GaitModel is model.GaitModel
    assert pinid.Trial is trial.Trial and pinid.load_trial is trial.load_trial
    assert pinid.identify is identification.identify
    assert pinid.IdentificationResult is identification.IdentificationResult
    assert pinid.replay is replay and pinid.replay_html is replay.replay_html
    for name in pinid.__all__:
        assert getattr(pinid, name) is not None, name
    assert set(pinid.__all__) <= set(dir(pinid))
    with pytest.raises(AttributeError, match="no attribute 'Identify'"):
        pinid.Identify  # noqa: B018


def test_pinid_urdf_loads_neither_meshcat_nor_the_bridge(tmp_path):
    out = _python(
        "import json, sys\n"
        "from pinid.cli import main\n"
        f"assert main(['urdf', '--participant', 'F1', '-o', {str(tmp_path / 'f1.urdf')!r}]) == 0\n"
        "print(json.dumps([m for m in ('meshcat', 'matplotlib', 'pinocchio', 'pinid._bridge',\n"
        "                              'pinid.replay') if m in sys.modules]))")
    assert json.loads(out.splitlines()[-1]) == []
    assert (tmp_path / "f1.urdf").read_text().lstrip().startswith("<")


def test_identify_takes_keywords_after_the_trial():
    """``identify(trial, *, …)``: a call cannot bind a setting by position."""
    import inspect

    from pinid.identification import identify

    parameters = list(inspect.signature(identify).parameters.values())
    assert parameters[0].name == "trial"
    assert parameters[0].kind is inspect.Parameter.POSITIONAL_OR_KEYWORD
    assert len(parameters) > 1
    positional = [p.name for p in parameters[1:] if p.kind is not inspect.Parameter.KEYWORD_ONLY]
    assert positional == []
    with pytest.raises(TypeError, match="positional"):
        identify(None, "ipopt")


def test_identify_and_the_command_line_share_their_defaults():
    """``pinid identify`` without flags runs what ``identify(trial)`` runs: the same first
    seed (one constant), starts, start gains, swing path and backend."""
    import inspect

    from pinid.cli import build_parser
    from pinid.identification import FIRST_SEED, identify

    library = {name: p.default for name, p in inspect.signature(identify).parameters.items()}
    args = build_parser().parse_args(["identify", "trial.json", "-o", "result.json"])
    assert library["seed"] == args.seed == FIRST_SEED
    for name in ("starts", "starts_from", "swing_path", "backend"):
        assert getattr(args, name) == library[name], name
