"""The file a test recipe's plain function writes one JSON line to per call (in whichever process ran it)."""

from __future__ import annotations

import json
import os
from typing import Any


def append(env: str, record: dict[str, Any]) -> None:
    """One line, with the calling process's pid, in the file named by $`env` (nothing when it is unset)."""
    path = os.environ.get(env)
    if path:
        with open(path, "a", encoding="utf-8") as f:
            f.write(json.dumps({**record, "pid": os.getpid()}) + "\n")


def read(path: str) -> list[dict[str, Any]]:
    """Every complete line written to `path` so far."""
    try:
        with open(path, encoding="utf-8") as f:
            return [json.loads(line) for line in f if line.endswith("\n")]
    except FileNotFoundError:
        return []
