"""Strict JSON for every Sugar loader: bounded, no NaN/Infinity, no duplicate or unknown keys.

Each reader fails with a `SerializationError` that names the offending field by its path
(``event.condition.tree.conditions[1].op: ...``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Collection
from typing import Any

from ._shown import shown
from .errors import SerializationError
from .limits import MAX_JSON_CHARS

_REQUIRED: Any = object()


class _Duplicated(dict[str, Any]):
    """An object in which a key occurred twice (found after parsing, to name its path)."""

    key: str


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    duplicate = None
    for key, value in pairs:
        if key in out and duplicate is None:
            duplicate = key
        out[key] = value
    if duplicate is None:
        return out
    marked = _Duplicated(out)
    marked.key = duplicate
    return marked


def _constant(token: str) -> Any:
    raise ValueError(f"{token} is not a JSON number (strict JSON has no NaN or Infinity)")


def _float(token: str) -> float:
    value = float(token)
    if math.isinf(value):
        raise ValueError(f"number {token[:40]} is beyond the range of a float")
    return value


def _refuse_duplicates(data: Any, what: str) -> None:
    stack: list[tuple[Any, str]] = [(data, what)]
    while stack:
        value, path = stack.pop()
        if isinstance(value, _Duplicated):
            raise SerializationError(f"{path}: duplicate key {value.key!r}")
        if isinstance(value, dict):
            stack.extend((v, f"{path}.{k}") for k, v in value.items())
        elif isinstance(value, list):
            stack.extend((v, f"{path}[{i}]") for i, v in enumerate(value))


def loads(text: str | bytes | bytearray, what: str) -> Any:
    """Parse strict JSON of at most MAX_JSON_CHARS; a SerializationError names `what` otherwise."""
    if not isinstance(text, (str, bytes, bytearray)):
        raise SerializationError(f"{what}: expected a JSON string, got {type(text).__name__}")
    if len(text) > MAX_JSON_CHARS:
        raise SerializationError(f"{what}: JSON text of {len(text)} characters is longer than the "
                                 f"limit of {MAX_JSON_CHARS}")
    try:
        data = json.loads(text, object_pairs_hook=_pairs, parse_constant=_constant, parse_float=_float)
    except RecursionError as exc:
        raise SerializationError(f"{what}: JSON nested too deeply") from exc
    except ValueError as exc:
        raise SerializationError(f"{what}: malformed JSON ({exc})") from exc
    _refuse_duplicates(data, what)
    return data


def dumps(data: Any, what: str) -> str:
    """Strict JSON text (no NaN or Infinity tokens) that `loads` reads back: at most MAX_JSON_CHARS."""
    try:
        text = json.dumps(data, allow_nan=False, separators=(",", ":"))
    except (TypeError, ValueError) as exc:
        raise SerializationError(f"{what}: cannot be written as JSON ({exc})") from exc
    if len(text) > MAX_JSON_CHARS:
        raise SerializationError(f"{what}: JSON text of {len(text)} characters is longer than the "
                                 f"limit of {MAX_JSON_CHARS} that loading takes")
    return text


def mapping(value: Any, where: str) -> dict[str, Any]:
    """A JSON object whose keys are data (topic names, keyword arguments, message fields).

    A dict handed to a ``from_dict`` need not come from JSON text: a key that is not a str
    (which JSON cannot have) is refused, naming it.
    """
    if not isinstance(value, dict):
        raise SerializationError(f"{where}: expected a JSON object, got {type(value).__name__}")
    not_str = [k for k in value if not isinstance(k, str)]
    if not_str:
        key = not_str[0]
        raise SerializationError(f"{where}: key {shown(key)} ({type(key).__name__}) is not a string; "
                                 "JSON object keys are strings")
    return value


def record(value: Any, where: str, keys: Collection[str]) -> dict[str, Any]:
    """A JSON object with a fixed set of fields: any other key is refused, naming it."""
    data = mapping(value, where)
    unknown = [k for k in data if k not in keys]
    if unknown:
        raise SerializationError(f"{where}: unknown field(s) {', '.join(repr(k) for k in unknown)}; "
                                 f"expected: {', '.join(keys)}")
    return data


def field(data: dict[str, Any], key: str, types: type | tuple[type, ...], where: str,
          default: Any = _REQUIRED) -> Any:
    """``data[key]`` checked against `types` (bool is never taken for a number)."""
    if key not in data:
        if default is _REQUIRED:
            raise SerializationError(f"{where}: missing field '{key}'")
        return default
    value = data[key]
    wanted = types if isinstance(types, tuple) else (types,)
    if isinstance(value, bool) and bool not in wanted:
        ok = False
    else:
        ok = isinstance(value, wanted)
    if not ok:
        names = " or ".join("null" if t is type(None) else t.__name__ for t in wanted)
        raise SerializationError(f"{where}.{key}: expected {names}, got {_show(value)}")
    return value


def _show(value: Any) -> str:
    try:
        return json.dumps(value)[:60]
    except (TypeError, ValueError):
        return repr(value)[:60]


HEADER = ("schema", "version")


def schema(data: dict[str, Any], name: str, version: int, where: str) -> None:
    """Check the ``schema``/``version`` header; a newer version is refused, not misread."""
    got = field(data, "schema", str, where)
    if got != name:
        raise SerializationError(f"{where}.schema: expected '{name}', got '{got}'")
    v = field(data, "version", int, where)
    if v != version:
        raise SerializationError(f"{where}.version: this Sugar reads version {version}, got {v}")
