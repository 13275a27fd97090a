"""`make setup` names a missing prerequisite and the package that provides it, before doing anything."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SETUP = Path(__file__).resolve().parents[3] / "scripts" / "setup.sh"


def _bin_dir(tmp_path: Path, tools: list[str]) -> Path:
    """A directory holding links to just `tools` (plus what bash itself needs)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ["bash", "dirname", *tools]:
        found = shutil.which(tool)
        if found:
            (bin_dir / tool).symlink_to(found)
    return bin_dir


def _run_setup(bin_dir: Path, python: str) -> subprocess.CompletedProcess[str]:
    env = {"PATH": str(bin_dir), "PYTHON": python, "HOME": os.environ.get("HOME", "/tmp")}
    return subprocess.run(["bash", str(SETUP)], env=env, capture_output=True, text=True, timeout=60,
                          check=False, executable=shutil.which("bash"))


@pytest.mark.skipif(not SETUP.exists(), reason="run from the workspace's source tree")
@pytest.mark.parametrize(("tools", "hint"), [
    (["cc", "c++"], "apt-get install cmake"),
    (["cmake", "c++"], "apt-get install build-essential"),
    (["cmake", "cc"], "apt-get install g++"),
], ids=["no_cmake", "no_c_compiler", "no_cxx_compiler"])
def test_missing_tool_is_named_with_its_package(tmp_path: Path, tools: list[str], hint: str) -> None:
    """Without cmake, a C or a C++ compiler, setup stops at once naming the Debian package."""
    result = _run_setup(_bin_dir(tmp_path, tools), sys.executable)
    assert result.returncode == 1, result.stdout + result.stderr
    assert hint in result.stderr, result.stderr
    assert "Traceback" not in result.stderr and "CMake Error" not in result.stderr


@pytest.mark.skipif(not SETUP.exists(), reason="run from the workspace's source tree")
def test_python_without_venv_is_named(tmp_path: Path) -> None:
    """A python3 that cannot make a venv (no ensurepip) is named with python3-venv."""
    fake = tmp_path / "python3"
    fake.write_text(f'#!/bin/sh\ncase "$*" in *ensurepip*) exit 1;; esac\nexec {sys.executable} "$@"\n')
    fake.chmod(0o755)
    result = _run_setup(_bin_dir(tmp_path, ["cmake", "cc", "c++"]), str(fake))
    assert result.returncode == 1 and "apt-get install python3-venv" in result.stderr, result.stderr


@pytest.mark.skipif(not SETUP.exists(), reason="run from the workspace's source tree")
def test_wrong_python_version_is_named(tmp_path: Path) -> None:
    """A Python other than 3.11/3.12 is refused, naming what the wheels need."""
    fake = tmp_path / "python3"
    fake.write_text('#!/bin/sh\ncase "$1" in -c) echo "3.9";; *) exit 1;; esac\n')
    fake.chmod(0o755)
    result = _run_setup(_bin_dir(tmp_path, ["cmake", "cc", "c++"]), str(fake))
    assert result.returncode == 1 and "Python 3.9 found: the ROS 2 Jazzy wheels need CPython 3.11 or 3.12" \
        in result.stderr, result.stderr


@pytest.mark.skipif(not SETUP.exists(), reason="run from the workspace's source tree")
def test_python_that_does_not_run_is_named(tmp_path: Path) -> None:
    """A PYTHON that is missing, or present but broken, is named as such."""
    bin_dir = _bin_dir(tmp_path, ["cmake", "cc", "c++"])
    result = _run_setup(bin_dir, str(tmp_path / "no-such-python"))
    assert result.returncode == 1 and "on PATH: install python3" in result.stderr, result.stderr
    broken = tmp_path / "python3"
    broken.write_text("#!/bin/sh\nexit 127\n")
    broken.chmod(0o755)
    result = _run_setup(bin_dir, str(broken))
    assert result.returncode == 1 and "does not run" in result.stderr, result.stderr
