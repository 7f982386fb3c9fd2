"""No function or method of ``pinid/`` or ``backends/`` is over 100 lines (``def`` to its last
line, docstring included): a longer one is split into named helpers."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MAX_LINES = 100
WAITING: dict[str, str] = {
    "pinid/io/c3d.py::read_c3d_trial": "the C3D reader, under rework in its own change",
}
"""Functions over the limit that a change under way splits, with what it is; an entry that is
no longer over the limit fails the test until it is removed, so the list only shrinks."""


def long_functions(source: str, max_lines: int = MAX_LINES) -> dict[str, int]:
    """Qualified name → lines of every (async) function of ``source`` over ``max_lines``."""
    found: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    lines = child.end_lineno - child.lineno + 1
                    if lines > max_lines:
                        found[name] = lines
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return found


def _repository_long_functions() -> dict[str, int]:
    return {f"{path.relative_to(REPO).as_posix()}::{name}": lines
            for package in ("pinid", "backends")
            for path in sorted((REPO / package).rglob("*.py"))
            for name, lines in long_functions(path.read_text(encoding="utf-8")).items()}


def test_no_function_is_over_100_lines():
    found = _repository_long_functions()
    new = {name: lines for name, lines in found.items() if name not in WAITING}
    assert not new, f"over {MAX_LINES} lines: {new}"
    done = sorted(set(WAITING) - set(found))
    assert not done, f"no longer over {MAX_LINES} lines, remove from WAITING: {done}"


def _function(name: str, statements: int, indent: str = "") -> list[str]:
    """A function of 1 + ``statements`` lines."""
    return [f"{indent}def {name}():"] + [f"{indent}    x{i} = {i}" for i in range(statements)]


def test_the_count_covers_methods_nested_functions_and_docstrings():
    source = "\n".join(
        ["class A:"] + _function("long", 99, "    ")[:1] + ['        """Doc."""']
        + _function("long", 99, "    ")[1:]  # 101 lines with its docstring
        + _function("exact", 99)  # 100 lines: at the limit
        + ["def outer():"] + _function("inner", 99, "    ") + ["    return inner"])  # 102, 100
    assert long_functions(source) == {"A.long": 101, "outer": 102}
    assert long_functions(source, max_lines=99) == {"A.long": 101, "exact": 100, "outer": 102,
                                                    "outer.inner": 100}
