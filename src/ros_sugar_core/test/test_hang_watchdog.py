"""The hang watchdog every package's setup.cfg arms: a hung test ends its pytest with every stack.

Each case runs a real pytest in a child process, with that package's pytest configuration, on a
tiny test file; the watchdog's 150 s is shortened to 2 s on the command line.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]
PACKAGES = ["ros_sugar_core", "ros_sugar_monitor", "ros_sugar_examples"]

HUNG_IN_PYTHON = """
import time

def test_fine():
    pass

def test_hangs():
    time.sleep(3600)
"""

# a regular expression's catastrophic backtracking stays in C and keeps the GIL: no Python-level
# time-out (a signal handler, a timer thread) could run while it does; rclpy hung this way once
HUNG_WITH_THE_GIL = """
import re

def test_hangs():
    assert re.match(r"(a+)+$", "a" * 60 + "b")
"""


def _run_pytest(package: str, tmp_path: Path, source: str) -> tuple[subprocess.CompletedProcess[str], float]:
    (tmp_path / "test_case.py").write_text(source)
    env = {k: v for k, v in os.environ.items() if k != "PYTEST_ADDOPTS"}  # colcon's: its junit file, -q
    began = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-c", str(SRC / package / "setup.cfg"),
         "-o", "faulthandler_timeout=2", str(tmp_path / "test_case.py")],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120, check=False)
    return done, time.monotonic() - began


@pytest.mark.skipif(not (SRC / "ros_sugar_core" / "setup.cfg").exists(), reason="run from the source tree")
@pytest.mark.parametrize(("package", "source"), [
    *[(package, HUNG_IN_PYTHON) for package in PACKAGES],
    ("ros_sugar_core", HUNG_WITH_THE_GIL),
], ids=[*PACKAGES, "holding_the_gil"])
def test_a_hung_test_ends_pytest_with_every_threads_stack(tmp_path: Path, package: str, source: str) -> None:
    done, took = _run_pytest(package, tmp_path, source)
    assert took < 60, f"pytest ran {took:.0f} s: the watchdog did not end it"
    assert done.returncode != 0
    assert "Timeout (0:00:02)!" in done.stderr, done.stderr
    stack = done.stderr.split("Timeout (0:00:02)!", 1)[1]
    assert 'test_case.py", line' in stack and "in test_hangs" in stack, done.stderr
    assert "passed" not in done.stdout, done.stdout  # cut before pytest's summary


@pytest.mark.skipif(not (SRC / "ros_sugar_core" / "setup.cfg").exists(), reason="run from the source tree")
def test_tests_that_end_in_time_are_not_stopped(tmp_path: Path) -> None:
    done, _ = _run_pytest("ros_sugar_core", tmp_path, "import time\n\ndef test_one():\n    time.sleep(1)\n")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "1 passed" in done.stdout and "Timeout" not in done.stderr
