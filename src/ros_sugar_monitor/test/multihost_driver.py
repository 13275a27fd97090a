"""Run by test_multihost.py on host A (a network namespace): the two-host recipe, until SIGINT."""

from __future__ import annotations

import sys

from multihost_components import build

if __name__ == "__main__":
    build(float(sys.argv[1]) if len(sys.argv) > 1 else 3.0).bringup()
