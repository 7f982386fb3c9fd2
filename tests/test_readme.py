"""The README's Python snippets run as written.

Every ```python block of README.md (read when the tests are collected, so edits to the README
are picked up) is executed statement by statement in a fresh namespace, in a working folder
holding the files the README's shell commands make and the snippets read (:data:`INPUTS`, made
by the cheapest equivalent command: the shortest synthetic trial ``pinid identify`` accepts).
Checked: no statement raises (a name the snippet leaves undefined fails it); every value an
expression statement shows is finite, and equals the number its trailing comment gives to the
comment's digits (``x  # 0.1522 kg m²``); every file a string literal names exists afterwards.

A snippet calling ``identify(`` solves the identification from several starts and runs only
with the slow tests.
"""

from __future__ import annotations

import ast
import io
import math
import re
import shutil
import subprocess
import sys
import tokenize
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FENCE = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)
FILE_LITERAL = re.compile(r"[\w./-]+\.(?:json|urdf|html|npz|c3d|csv|toml)")
COMMENTED_NUMBER = re.compile(r"#\s*(-?\d+(?:\.(\d+))?)(?![\w.])")
SLOW_CALLS = {"identify(": "pinid.identify solves the NLP from several starts: minutes"}
SYNTH_DURATION_S = 2.0
"""The shortest synthetic trial with the three swings pinid's informed start needs."""


def python_snippets(text: str) -> list[str]:
    """The bodies of the ```python fenced blocks of a Markdown text, in order."""
    return [match.group(1) for match in FENCE.finditer(text)]


def _pinid(*args: str, cwd: Path) -> None:
    run = subprocess.run([sys.executable, "-P", "-m", "pinid.cli", *args], cwd=cwd,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]


def _table1_urdfs(folder: Path) -> None:
    """``pinid urdf --table1 --out-dir urdf/``."""
    _pinid("urdf", "--table1", "--out-dir", "urdf/", cwd=folder)


def _f1_trial(folder: Path) -> None:
    """``pinid synth --participant F1 --speed 1.2 --seed 1 -o f1.json``, at the shortest
    duration the identification accepts."""
    _pinid("synth", "--participant", "F1", "--speed", "1.2", "--duration",
           str(SYNTH_DURATION_S), "--seed", "1", "-o", "f1.json", cwd=folder)


INPUTS: dict[str, Callable[[Path], None]] = {
    "urdf/F1.urdf": _table1_urdfs,
    "f1.json": _f1_trial,
}
"""Files the README's shell commands make that its snippets read, and how to make them."""


SNIPPETS = python_snippets(README.read_text(encoding="utf-8"))


def _params() -> list:
    params = []
    for index, snippet in enumerate(SNIPPETS):
        reasons = [reason for call, reason in SLOW_CALLS.items() if call in snippet]
        marks = [pytest.mark.slow] if reasons else []
        params.append(pytest.param(snippet, marks=marks, id=f"snippet{index + 1}"))
    return params


@pytest.fixture(scope="session")
def inputs_folder(tmp_path_factory) -> Path:
    """A folder where the :data:`INPUTS` are made on first use."""
    return tmp_path_factory.mktemp("readme-inputs")


def file_literals(snippet: str) -> set[str]:
    """The string literals of ``snippet`` that name a file."""
    return {node.value for node in ast.walk(ast.parse(snippet))
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and FILE_LITERAL.fullmatch(node.value)}


def _workspace(snippet: str, inputs: Path, folder: Path) -> None:
    """Copy the inputs ``snippet`` names into ``folder``, making each once in ``inputs``."""
    named = file_literals(snippet)
    for name, make in INPUTS.items():
        if name not in named:
            continue
        if not (inputs / name).exists():
            make(inputs)
        assert (inputs / name).exists(), f"{make.__name__} did not make {name}"
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(inputs / name, folder / name)


def _comments(snippet: str) -> dict[int, str]:
    """Line number → the comment on it."""
    tokens = tokenize.generate_tokens(io.StringIO(snippet).readline)
    return {token.start[0]: token.string for token in tokens if token.type == tokenize.COMMENT}


def _numbers(value: object) -> list[float]:
    """The numbers in a shown value (scalars, arrays, CasADi matrices, tuples of them)."""
    if isinstance(value, tuple | list):
        return [number for item in value for number in _numbers(item)]
    if isinstance(value, bool | str) or value is None:
        return []
    if isinstance(value, int | float | np.ndarray | np.generic):
        return np.asarray(value, dtype=float).ravel().tolist()
    if hasattr(value, "full"):  # casadi.DM
        return np.asarray(value.full(), dtype=float).ravel().tolist()
    return []


def _check_commented_value(value: object, comment: str, line: int) -> None:
    match = COMMENTED_NUMBER.match(comment)
    if match is None:
        return
    numbers = _numbers(value)
    assert len(numbers) == 1, f"line {line}: {comment!r} beside {value!r}"
    decimals = len(match.group(2) or "")
    assert round(numbers[0], decimals) == pytest.approx(float(match.group(1))), (
        f"line {line}: {numbers[0]} is not {comment!r}")


def run_snippet(snippet: str) -> dict[str, object]:
    """Execute ``snippet`` in the current folder; check each shown value; return the names."""
    tree = ast.parse(snippet)
    comments = _comments(snippet)
    namespace: dict[str, object] = {"__name__": "__readme__"}
    for statement in tree.body:
        module = ast.Module(body=[statement], type_ignores=[])
        if isinstance(statement, ast.Expr):
            value = eval(compile(ast.Expression(statement.value), "README.md", "eval"), namespace)
            numbers = _numbers(value)
            assert all(math.isfinite(number) for number in numbers), (
                f"line {statement.lineno}: {value!r}")
            comment = comments.get(statement.end_lineno, "")
            _check_commented_value(value, comment, statement.lineno)
        else:
            exec(compile(module, "README.md", "exec"), namespace)
    return namespace


def test_readme_has_python_snippets():
    assert SNIPPETS, "README.md has no ```python block"


@pytest.mark.parametrize("snippet", _params())
def test_snippet_runs(snippet, inputs_folder, tmp_path, monkeypatch):
    _workspace(snippet, inputs_folder, tmp_path)
    monkeypatch.chdir(tmp_path)
    run_snippet(snippet)
    for name in file_literals(snippet):
        assert (tmp_path / name).exists(), f"{name} (named in the snippet) is not there"


def test_checks_can_fail(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(AssertionError, match="is not"):
        run_snippet("x = 0.1234\nx  # 0.1522 kg m²\n")
    with pytest.raises(AssertionError):
        run_snippet("float('nan')\n")
    with pytest.raises(NameError):
        run_snippet("undefined_name + 1\n")
    assert run_snippet("y = 2.0\ny * 0.5  # 1.0\n")["y"] == 2.0
    assert python_snippets("```python\nx = 1\n```\n```bash\nls\n```\n") == ["x = 1\n"]
