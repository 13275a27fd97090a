"""`shown(value)`: a value for an error message or a log line, bounded and never raising.

User values reach error messages: a reference of 5000 digits (``repr`` raises ValueError past
4300 digits), a list nested 5000 deep (``repr`` raises RecursionError), a 10 MB string, an
exception whose ``__str__`` raises. Every such message formats them through here.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Callable
from typing import Any

MAX_SHOWN = 400  # characters of one shown value


class _Repr(reprlib.Repr):
    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() <= 10000:  # about 3000 digits: repr works (it raises past 4300), then shortened
            return super().repr_int(x, level)
        return f"<int of {int(x.bit_length() * math.log10(2)) + 1} digits>"


_REPR = _Repr()  # (keyword arguments only from Python 3.12)
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 4, 20, 20, 20, 200, 200


def shown(value: Any, text: Callable[[Any], str] | None = None) -> str:
    """``repr(value)`` (or ``text(value)``), at most MAX_SHOWN characters; a placeholder if it raises."""
    try:
        out = _REPR.repr(value) if text is None else text(value)
    except Exception as exc:  # RecursionError, ValueError of a huge int, a raising __str__ or __repr__
        return f"<{type(value).__name__} that cannot be shown: {type(exc).__name__}>"
    return out if len(out) <= MAX_SHOWN else out[:MAX_SHOWN] + "..."
