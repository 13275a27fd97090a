"""`make setup` names a missing prerequisite and the package that provides it, before doing anything."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SETUP = Path(__file__).resolve().parents[3] / "scripts" / "setup.sh"
FIND_PYTHON = SETUP.parent / "find-python.sh"


def _bin_dir(tmp_path: Path, tools: list[str]) -> Path:
    """A directory holding links to just `tools` (plus what bash itself needs)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ["bash", "dirname", *tools]:
        found = shutil.which(tool)
        if found:
            (bin_dir / tool).symlink_to(found)
    return bin_dir


def _run_setup(bin_dir: Path, python: str, **extra: str) -> subprocess.CompletedProcess[str]:
    env = {"PATH": str(bin_dir), "PYTHON": python, "HOME": os.environ.get("HOME", "/tmp"), **extra}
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


@pytest.mark.skipif(not SETUP.exists(), reason="run from the workspace's source tree")
def test_workspace_of_another_version_is_refused(tmp_path: Path) -> None:
    """SUGAR_ENV=3.12 with a PYTHON that is 3.11 stops before building anything, naming both."""
    fake = tmp_path / "python3"
    fake.write_text('#!/bin/sh\ncase "$1" in -c) echo "3.11";; *) exit 1;; esac\n')
    fake.chmod(0o755)
    result = _run_setup(_bin_dir(tmp_path, ["cmake", "cc", "c++"]), str(fake), SUGAR_ENV="3.12")
    assert result.returncode == 1, result.stdout + result.stderr
    assert "SUGAR_ENV=3.12 names Python 3.12, but" in result.stderr and "is 3.11" in result.stderr, result.stderr
    assert "creating" not in result.stdout


@pytest.mark.skipif(not FIND_PYTHON.exists(), reason="run from the workspace's source tree")
def test_find_python_skips_a_broken_shim_for_pyenv_versions(tmp_path: Path) -> None:
    """A pythonX.Y on PATH that does not run (pyenv's shim without PYENV_VERSION) is passed over
    for the interpreter under $PYENV_ROOT/versions; a version found nowhere is named."""
    want = f"{sys.version_info[0]}.{sys.version_info[1]}"
    bin_dir = _bin_dir(tmp_path, ["ls", "sort"])
    shim = bin_dir / f"python{want}"
    shim.write_text("#!/bin/sh\necho 'pyenv: python: command not found' >&2\nexit 127\n")
    shim.chmod(0o755)
    real = tmp_path / "pyenv" / "versions" / f"{want}.99" / "bin" / f"python{want}"
    real.parent.mkdir(parents=True)
    real.symlink_to(sys.executable)
    env = {"PATH": str(bin_dir), "PYENV_ROOT": str(tmp_path / "pyenv"), "HOME": str(tmp_path)}
    found = subprocess.run(["bash", str(FIND_PYTHON), want], env=env, capture_output=True, text=True,
                           timeout=60, check=False, executable=shutil.which("bash"))
    assert found.returncode == 0, found.stderr
    assert found.stdout.strip() == str(real)
    missing = subprocess.run(["bash", str(FIND_PYTHON), "3.99"], env=env, capture_output=True, text=True,
                             timeout=60, check=False, executable=shutil.which("bash"))
    assert missing.returncode == 1 and "no working CPython 3.99" in missing.stderr and "PYTHON_3_99" in missing.stderr
