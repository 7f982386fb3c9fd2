"""CLI: `slip synth`, `slip identify`, error exit codes, run_demo."""

import argparse
import json

from pinid.cli import main
from pinid.cli.slip import add_parser as add_slip_parser
from pinid.slip import run_demo


def test_add_slip_parser_registers_commands():
    p = argparse.ArgumentParser(prog="pinid")
    sub = p.add_subparsers(dest="command")
    add_slip_parser(sub)
    ns = p.parse_args(["slip", "synth", "--subjects", "12", "--steps", "600", "--seed", "1",
                       "-o", "slip.npz"])
    assert (ns.subjects, ns.steps, ns.seed, str(ns.output)) == (12, 600, 1, "slip.npz")
    assert callable(ns.func)
    ns = p.parse_args(["slip", "identify", "slip.npz", "-o", "slip_report/"])
    assert str(ns.data) == "slip.npz" and callable(ns.func)


def test_synth_and_identify_end_to_end(tmp_path, capsys):
    data = tmp_path / "slip.npz"
    assert main(["slip", "synth", "--subjects", "2", "--steps", "80", "--seed", "2",
                 "-o", str(data), "-q"]) == 0
    assert data.is_file()
    out = tmp_path / "rep"
    assert main(["slip", "identify", str(data), "-o", str(out), "--bootstrap", "50"]) == 0
    printed = capsys.readouterr().out
    assert "K rel. error" in printed
    items = json.loads((out / "identified.json").read_text())
    assert len(items) == 2 and "truth" in items[0]


def test_errors_are_exit_codes_not_tracebacks(tmp_path, capsys):
    assert main(["slip", "identify", str(tmp_path / "nope.npz"), "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "data file" in err and "Traceback" not in err
    assert main(["slip", "synth", "--subjects", "0", "-o", str(tmp_path / "x.npz")]) == 2
    assert "subjects" in capsys.readouterr().err


def test_run_demo(tmp_path):
    s = run_demo(tmp_path)
    assert s["subjects"] == 3
    assert all(e < 0.05 for e in s["K_rel_error"]["linear"])
    assert (tmp_path / "slip_report" / "report.md").is_file()
