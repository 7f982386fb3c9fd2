"""The text around the code says what and why, never what a run measured.

Docstrings and comments of ``pinid/`` and ``backends/`` carry no run log: no trial names in
the possessive, no dated or numbered runs or sessions, no narrative of what a run measured,
with the iterations and seconds it took (measurements belong to ``docs/benchmarks.md`` and the
benches). ``backends/`` knows NLPs only, so its text names nothing of gait. The tests' own
docstrings and comments carry no such narrative either (there the Table-1 participants they
use, F1 or M3, are inputs, not runs).
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

RUN_LOG = {
    "a trial's name": re.compile(r"\b[FMS]\d+'s\b"),
    "a date": re.compile(r"\b(19|20)\d\d-\d\d-\d\d\b"),
    "a numbered run or session": re.compile(r"(?i)\b(session|run|attempt) #?\d+\b"),
    "a measurement narrative": re.compile(r"(?i)\bmeasured(\s+on\b|\s*:)|"
                                          r"\bsession measurements?\b"),
    "what a run took": re.compile(r"(?i)\btook\s+[\d,.]+\s*(s|ms|min|minutes|seconds|"
                                  r"iterations?)\b"),
    "iterations and seconds": re.compile(r"(?i)\b\d[\d,]*\s+iterations?,\s*[\d,.]+\s*s\b"),
}
"""Patterns that read as a run log, by what they are."""

GAIT = re.compile(r"(?i)\b(gait|walk\w*|stance|swing(?!-up)|foot|feet|heels?|toes?|belt|"
                  r"participants?|pelvis|knees?|hips?|ankles?|gains?|identif\w*|"
                  r"trials?(?!\s+(points?|steps?)\b)|[FMS]\d)\b")
"""Gait words ``backends/`` must not use (a filter's "trial point" is an NLP word)."""


def code_texts(source: str) -> list[tuple[int, str]]:
    """(line, text) of every comment (by ``tokenize``) and docstring (by ``ast``: a string
    statement in a module, class or function body, attribute docstrings included)."""
    texts = [(token.start[0], token.string)
             for token in tokenize.generate_tokens(io.StringIO(source).readline)
             if token.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(source)):
        body = getattr(node, "body", None)
        for statement in body if isinstance(body, list) else []:  # a lambda's is an expression
            if (isinstance(statement, ast.Expr) and isinstance(statement.value, ast.Constant)
                    and isinstance(statement.value.value, str)):
                texts.append((statement.lineno, statement.value.value))
    return texts


def findings(text: str, gait: bool = False) -> list[str]:
    """What in ``text`` reads as a run log (or, with ``gait``, names gait): "kind: match"."""
    found = [f"{kind}: {match.group(0)!r}" for kind, pattern in RUN_LOG.items()
             for match in pattern.finditer(text)]
    if gait:
        found += [f"gait: {match.group(0)!r}" for match in GAIT.finditer(text)]
    return found


def source_findings(source: str, gait: bool = False) -> list[str]:
    """``findings`` of every comment and docstring of ``source``, each with its line."""
    return [f"{line}: {found}" for line, text in code_texts(source)
            for found in findings(text, gait)]


def _package_findings(package: str, gait: bool) -> list[str]:
    return [f"{path.relative_to(REPO)}:{found}"
            for path in sorted((REPO / package).rglob("*.py"))
            for found in source_findings(path.read_text(encoding="utf-8"), gait)]


def test_no_run_log_in_the_tests_text():
    found = [entry for entry in _package_findings("tests", gait=False)
             if "a trial's name" not in entry]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("package", ["pinid", "backends"])
def test_no_run_log_in_docstrings_or_comments(package):
    found = _package_findings(package, gait=False)
    assert not found, "\n".join(found)


def test_backends_names_no_gait():
    found = _package_findings("backends", gait=True)
    assert not found, "\n".join(found)


PLANTED = '''"""Module.

Measured on a 10-s trial: 3587 iterations, 1230 s.
"""

LIMIT = 3
"""S1's last stage ended here (session 12, 2026-12-25)."""


def f():
    """Fast."""
    return 1  # F1's first start took 44 s
'''


def test_the_checker_finds_planted_run_logs():
    found = source_findings(PLANTED)
    kinds = {entry.split(": ")[1] for entry in found}
    assert kinds == set(RUN_LOG), found
    lines = {int(entry.split(":")[0]) for entry in found}
    assert lines == {1, 7, 12}, found  # the module docstring, the attribute's, the comment


@pytest.mark.parametrize("text", [
    "stops after 3,000 iterations, 1,230 s in all", "S1's first start", "M5's trial",
    "measured: 13 iterations", "run 3 of the study", "on 2026-01-31", "it took 28 s",
])
def test_each_run_log_pattern_fires(text):
    assert findings(text)


@pytest.mark.parametrize("text", [
    "the barrier keeps each trial point inside the bounds", "at most 60 iterations per phase",
    "Kp 500-5000 N m/rad", "the paper's S2 fit", "the measured swings of a trial",
    "cart-pole swing-up", "a step of 0.1 s",
])
def test_what_and_why_passes(text):
    assert findings(text, gait=text.startswith(("the barrier", "cart-pole"))) == []


@pytest.mark.parametrize("text", ["a 10-s gait NLP", "the stance foot", "F1", "the gains",
                                  "a synthetic trial", "the identification's stages"])
def test_gait_words_are_found(text):
    assert findings(text, gait=True)
    assert not findings(text)
