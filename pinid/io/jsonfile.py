"""Reading pinid's JSON files: regular files only, strict JSON, bounded nesting.

Python's ``json`` reports some defects badly: a duplicated key silently keeps the last value
and a deeply nested document ends in a ``RecursionError``. :func:`read_json` turns each into
one :class:`~pinid.errors.PathError` naming the file. ``NaN`` is read (Python writes it for a
failed start's RMS); the schema checks refuse it wherever a finite number belongs.
"""

from __future__ import annotations

import json
import os
from typing import Any

from ..errors import PathError
from .paths import read_input_text

MAX_DEPTH = 32
"""Deepest nesting of objects and lists accepted (pinid's files nest at most 5 deep)."""


class _Duplicate(ValueError):
    pass


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    result = dict(pairs)
    if len(result) != len(pairs):
        seen: set[str] = set()
        key = next(k for k, _ in pairs if k in seen or seen.add(k))  # type: ignore[func-returns-value]
        raise _Duplicate(key)
    return result


def depth(data: Any) -> int:
    """Nesting depth of parsed JSON (a scalar is 0, ``[1]`` is 1), without recursion."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        value, level = stack.pop()
        children = value.values() if isinstance(value, dict) else value
        if isinstance(value, dict | list):
            deepest = max(deepest, level)
            stack.extend((child, level + 1) for child in children
                         if isinstance(child, dict | list))
    return deepest


def parse_json(text: str, field: str = "path", source: str = "the file") -> Any:
    """Parse strict JSON ``text``; :class:`PathError` naming ``source`` on any defect."""
    expected = "a pinid JSON file"
    try:
        data = json.loads(text, object_pairs_hook=_object)
    except _Duplicate as error:
        raise PathError(field, f"{source} repeats the key {error.args[0]!r}", expected) from None
    except RecursionError:
        raise PathError(field, f"{source} nests deeper than {MAX_DEPTH} levels", expected) \
            from None
    except ValueError as error:  # JSONDecodeError
        raise PathError(field, f"{source} is not a JSON file ({error})", expected) from None
    if depth(data) > MAX_DEPTH:
        raise PathError(field, f"{source} nests deeper than {MAX_DEPTH} levels", expected)
    return data


def read_json(path: str | os.PathLike, field: str = "path") -> Any:
    """Read and parse a JSON file (a regular file; never blocks on a pipe)."""
    return parse_json(read_input_text(path, field), field, str(path))
