"""Read JSON objects field by field, failing with the path of the offending field."""

from __future__ import annotations

import json
from typing import Any

from ..errors import SerializationError

_REQUIRED: Any = object()


def loads(text: str | bytes, what: str) -> Any:
    """`json.loads` with a SerializationError naming `what` for malformed or absurdly deep input."""
    if not isinstance(text, (str, bytes, bytearray)):
        raise SerializationError(f"{what}: expected a JSON string, got {type(text).__name__}")
    try:
        return json.loads(text)
    except RecursionError:
        raise SerializationError(f"{what}: JSON nested too deeply") from None
    except ValueError as exc:
        raise SerializationError(f"{what}: malformed JSON ({exc})") from None


def dumps(data: Any, what: str) -> str:
    try:
        return json.dumps(data, allow_nan=True, separators=(",", ":"))
    except (TypeError, ValueError) as exc:
        raise SerializationError(f"{what}: cannot be written as JSON ({exc})") from None


def obj(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise SerializationError(f"{where}: expected a JSON object, got {type(value).__name__}")
    return value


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
        raise SerializationError(f"{where}.{key}: expected {names}, got {json.dumps(value)[:60]}")
    return value


def schema(data: dict[str, Any], name: str, version: int, where: str) -> None:
    """Check the ``schema``/``version`` header; a newer version is refused, not misread."""
    got = field(data, "schema", str, where)
    if got != name:
        raise SerializationError(f"{where}.schema: expected '{name}', got '{got}'")
    v = field(data, "version", int, where)
    if v != version:
        raise SerializationError(f"{where}.version: this Sugar reads version {version}, got {v}")
