"""Helpers for pinid's frozen settings dataclasses (:class:`~pinid.synthetic.SyntheticSettings`,
:class:`~pinid.identification.Formulation`, :class:`~pinid.identification.StartStrategy`).

Each field carries its help text in ``metadata["help"]``; the command line reads defaults and
help from the dataclass, so they are written once.
"""

from __future__ import annotations

import dataclasses
from typing import Any


def field_help(cls, name: str) -> str:
    """The help text of field ``name`` of settings class ``cls``, with its default."""
    found = {f.name: f for f in dataclasses.fields(cls)}[name]
    return f"{found.metadata['help']} (default {default(cls, name)})"


def default(cls, name: str) -> Any:
    """The default value of field ``name`` of settings class ``cls`` (without building one)."""
    found = {f.name: f for f in dataclasses.fields(cls)}[name]
    if found.default is not dataclasses.MISSING:
        return found.default
    return found.default_factory()


def known_fields(cls, data: dict[str, Any]) -> dict[str, Any]:
    """The entries of ``data`` that are fields of ``cls`` (to rebuild it from a saved dict)."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {key: value for key, value in data.items() if key in names}


def setting(default: Any = dataclasses.MISSING, text: str = "", *,
            factory: Any = dataclasses.MISSING) -> Any:
    """A settings field: its default (or default ``factory``) and its help ``text``."""
    return dataclasses.field(default=default, default_factory=factory, metadata={"help": text})
