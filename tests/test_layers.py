"""pinid's import structure: no import cycle, and imports only run down the layers.

Every module under ``pinid/`` is parsed with :mod:`ast`; every ``import`` and ``from … import``
counts, at module level, inside functions or under ``TYPE_CHECKING``, relative or absolute.
``backends/`` is checked for cycles the same way.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

LAYERS: tuple[tuple[str, ...], ...] = (
    ("pinid.conventions", "pinid.errors", "pinid.io", "pinid.settings", "pinid.limits",
     "pinid.gains"),
    ("pinid.anthropometry", "pinid.urdf"),
    ("pinid._bridge", "pinid.bridge", "pinid.model", "pinid.contact", "pinid.kinematics",
     "pinid.simulate"),
    ("pinid.trial", "pinid.events", "pinid.phases", "pinid.swing_path", "pinid.reference"),
    ("pinid.collocation", "pinid.controller", "pinid.closed_loop"),
    ("pinid.periodic", "pinid.synthetic"),
    # benchmark builds the identification NLP for bench/, so it sits with identification.
    ("pinid.identification", "pinid.uncertainty", "pinid.benchmark"),
    ("pinid.replay", "pinid._meshcat_server", "pinid.io.moore", "pinid.io.moore_export",
     "pinid.io.moore_files", "pinid.io.table", "pinid.io.c3d",
     "pinid.io.c3d_export"),
    ("pinid.slip",),
    ("pinid.study", "pinid.cli", "pinid"),
)
"""Layers from the bottom up. A module may import its own layer and the layers below it. An
entry covers its submodules (``pinid.replay`` covers ``pinid.replay.scene``); ``pinid`` is the
package itself, the lazy façade of the public API."""

INDEPENDENT: dict[str, str] = {"pinid.slip": "pinid.errors pinid.io"}
"""Packages that stand apart from the gait pipeline: what they may import besides themselves
(module prefixes, space-separated)."""

KNOWN_VIOLATIONS: frozenset[tuple[str, str]] = frozenset()
"""Edges (importer, imported) that break the layering today and are being fixed. Empty this set
as they go: the tests fail for any other violation, and for an entry that no longer occurs."""


EXTENSION_MODULES = ("pinid._bridge",)
"""Compiled modules (CMakeLists.txt builds them at install time; a source checkout lacks them)."""


def module_files(package: str) -> dict[str, Path | None]:
    """Dotted name → source file of every module in ``package`` (extension modules: None)."""
    modules: dict[str, Path | None] = {}
    for path in sorted((REPO / package).rglob("*.py")):
        parts = list(path.relative_to(REPO).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    for name in EXTENSION_MODULES:
        if name.startswith(package + "."):
            modules.setdefault(name, None)
    return modules


def imported_names(module: str, path: Path, known: Iterable[str]) -> set[str]:
    """The modules (dotted, any package) that ``module`` imports anywhere in its file."""
    return imports_in_source(module, path.read_text(encoding="utf-8"),
                             path.name == "__init__.py", known)


def imports_in_source(module: str, source: str, is_package: bool, known: Iterable[str]
                      ) -> set[str]:
    """The modules ``module`` imports in ``source``; ``known`` tells modules from other names."""
    known = set(known)
    package = module if is_package else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = parts[:len(parts) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:  # ``from pinid import _bridge`` imports a module
                child = f"{target}.{alias.name}"
                names.add(child if child in known else target)
    names.discard(module)
    return names


def package_graph(package: str) -> dict[str, set[str]]:
    """Importer → the modules of ``package`` it imports."""
    modules = module_files(package)
    return {m: {n for n in imported_names(m, p, modules) if n.split(".")[0] == package}
            for m, p in modules.items() if p is not None}


def pinid_graph() -> dict[str, set[str]]:
    """Importer → the pinid modules it imports."""
    return package_graph("pinid")


def table_entry(module: str) -> str | None:
    """The layer-table entry covering ``module`` (the longest matching prefix)."""
    entries = [e for layer in LAYERS for e in layer
               if module == e or (e != "pinid" and module.startswith(e + "."))]
    return max(entries, key=len) if entries else None


def layer_of(module: str) -> int:
    entry = table_entry(module)
    return next(i for i, layer in enumerate(LAYERS) if entry in layer)


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components with more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for successor in graph.get(node, ()):
            if successor not in index:
                visit(successor)
                low[node] = min(low[node], low[successor])
            elif successor in on_stack:
                low[node] = min(low[node], index[successor])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def violations(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """Edges that import a higher layer, or leave an independent package."""
    bad = set()
    for importer, imported in graph.items():
        own = table_entry(importer)
        for target in imported:
            if table_entry(target) is None:
                continue  # reported by test_every_module_has_a_layer
            if own in INDEPENDENT:
                allowed = (own, *INDEPENDENT[own].split())
                if not any(target == a or target.startswith(a + ".") for a in allowed):
                    bad.add((importer, target))
            elif table_entry(target) in INDEPENDENT and layer_of(importer) <= layer_of(target):
                bad.add((importer, target))
            elif layer_of(target) > layer_of(importer):
                bad.add((importer, target))
    return bad


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return pinid_graph()


def test_every_module_has_a_layer(graph):
    modules = set(graph) | {n for targets in graph.values() for n in targets}
    missing = sorted(m for m in modules if table_entry(m) is None)
    assert not missing, "; ".join(f"add {m} to the layer table LAYERS in tests/test_layers.py"
                                  for m in missing)


def test_no_import_cycle(graph):
    without_known = {m: targets - {t for (i, t) in KNOWN_VIOLATIONS if i == m}
                     for m, targets in graph.items()}
    cycles = strongly_connected(without_known)
    assert not cycles, f"import cycles among pinid modules: {cycles}"


def test_no_import_cycle_in_backends():
    """``backends`` has no layer table, but no cycle either (``TYPE_CHECKING`` imports count:
    a hint-only import is still a dependency a reader has to follow)."""
    cycles = strongly_connected(package_graph("backends"))
    assert not cycles, f"import cycles among backends modules: {cycles}"


def test_imports_run_down_the_layers(graph):
    new = sorted(violations(graph) - KNOWN_VIOLATIONS)
    assert not new, "imports of a higher layer (importer → imported): " + ", ".join(
        f"{i} → {t} (layer {layer_of(i)} → {layer_of(t)})" for i, t in new)


def test_known_violations_still_occur(graph):
    gone = sorted(KNOWN_VIOLATIONS - violations(graph))
    assert not gone, f"fixed, remove from KNOWN_VIOLATIONS: {gone}"


def test_backends_know_nothing_of_pinid():
    modules = module_files("backends")
    leaks = {m: sorted(n for n in imported_names(m, p, modules) if n.split(".")[0] == "pinid")
             for m, p in modules.items() if p is not None}
    assert not {m: n for m, n in leaks.items() if n}


def test_the_checks_catch_what_they_should():
    """A cycle, an upward import and a module outside the table are found."""
    graph = {"pinid.errors": {"pinid.model"}, "pinid.model": {"pinid.errors"},
             "pinid.trial": {"pinid.cli.synth"}, "pinid.slip.model": {"pinid.model"}}
    assert strongly_connected(graph) == [["pinid.errors", "pinid.model"]]
    assert violations(graph) == {("pinid.errors", "pinid.model"),
                                 ("pinid.trial", "pinid.cli.synth"),
                                 ("pinid.slip.model", "pinid.model")}
    assert table_entry("pinid.gait_events") is None
    assert table_entry("pinid.replay.scene") == "pinid.replay"
    assert table_entry("pinid.replay_tools") is None
    assert layer_of("pinid") == layer_of("pinid.cli") == len(LAYERS) - 1
    source = ("from . import scene\nfrom .sources import Motion\nfrom ..model import GaitModel\n"
              "import pinid.trial, numpy\n"
              "def f():\n    from pinid import _bridge, Participant\n"
              "    if True:\n        from ..identification import identify\n"
              "from typing import TYPE_CHECKING\n"
              "if TYPE_CHECKING:\n    from ..study import Study\n")
    known = {"pinid.replay.scene", "pinid.replay.sources", "pinid._bridge", "pinid.model"}
    assert imports_in_source("pinid.replay.html", source, False, known) == {
        "pinid.replay.scene", "pinid.replay.sources", "pinid.model", "pinid.trial", "numpy",
        "pinid._bridge", "pinid", "pinid.identification", "typing", "pinid.study"}
    assert imports_in_source("pinid.replay", "from . import scene\n", True, known) == {
        "pinid.replay.scene"}
