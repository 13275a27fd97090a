"""Run by test_multihost.py on host A (a network namespace): the two-host recipe, until SIGINT.
``multihost_driver.py [HOST_TIMEOUT] [--one-host]`` (``--one-host``: every component on host A)."""

from __future__ import annotations

import sys

from multihost_components import build

if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--one-host"]
    build(float(args[0]) if args else 3.0, one_host="--one-host" in sys.argv[1:]).bringup()
