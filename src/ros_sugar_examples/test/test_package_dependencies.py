"""Every package.xml declares what its Python imports, under its rosdep key (so rosdep can install it)."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]
PYTHON_PACKAGES = ["ros_sugar_core", "ros_sugar_monitor", "ros_sugar_examples"]
# Python libraries by their rosdep keys; anything else imported must be a ROS package of that name
ROSDEP_KEYS = {"attrs": "python3-attrs", "numpy": "python3-numpy", "pytest": "python3-pytest",
               "hypothesis": "python3-hypothesis", "yaml": "python3-yaml", "matplotlib": "python3-matplotlib",
               "mcap": "python3-mcap", "mcap_ros2": "python3-mcap-ros2-support", "zstandard": "python3-zstandard",
               "lz4": "python3-lz4", "aiohttp": "python3-aiohttp"}
WORKSPACE_MODULES = {"ros_sugar": "ros_sugar_core"}  # Python package -> colcon package
NOT_DEPENDENCIES = {"setuptools"}  # ament_python's build tool


def _imports(files: list[Path]) -> set[str]:
    """Top-level names of every absolute import in `files`, lazy ones inside functions included."""
    names: set[str] = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def _keys(package: str, files: list[Path]) -> set[str]:
    """The rosdep keys `files` of `package` need."""
    local = {p.parent.name for p in files if p.name == "__init__.py"} | {p.stem for p in files}
    keys: set[str] = set()
    for name in _imports(files) - local - set(sys.stdlib_module_names) - NOT_DEPENDENCIES - {"__future__"}:
        key = ROSDEP_KEYS.get(name, WORKSPACE_MODULES.get(name, name))
        if key != package:
            keys.add(key)
    return keys


def _split(package: str) -> tuple[list[Path], list[Path]]:
    """(runtime modules, test-time modules) of `package`: tests and `testing` helpers are test-time."""
    runtime: list[Path] = []
    test_time: list[Path] = []
    for path in (SRC / package).rglob("*.py"):
        parts = path.relative_to(SRC / package).parts
        if parts[0] == "test" or "testing" in parts or path.stem == "testing":
            test_time.append(path)
        elif path.name != "setup.py":
            runtime.append(path)
    return runtime, test_time


def _declared(package: str, *tags: str) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {str(e.text).strip() for tag in tags for e in root.iter(tag)}


@pytest.mark.skipif(not (SRC / "ros_sugar_core" / "package.xml").exists(), reason="run from the source tree")
@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_runtime_imports_are_declared(package: str) -> None:
    """What the package's own modules import is a <depend> or <exec_depend> of its package.xml."""
    missing = _keys(package, _split(package)[0]) - _declared(package, "depend", "exec_depend")
    assert not missing, f"{package}/package.xml lacks <exec_depend> for {sorted(missing)}"


@pytest.mark.skipif(not (SRC / "ros_sugar_core" / "package.xml").exists(), reason="run from the source tree")
@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_test_imports_are_declared(package: str) -> None:
    """What the package's tests and `testing` helpers import is declared too (<test_depend> will do)."""
    missing = _keys(package, _split(package)[1]) - _declared(package, "depend", "exec_depend", "test_depend")
    assert not missing, f"{package}/package.xml lacks <test_depend> for {sorted(missing)}"


def test_the_check_sees_a_missing_dependency(tmp_path: Path) -> None:
    """A lazy numpy import inside a function is found and named by its rosdep key."""
    module = tmp_path / "m.py"
    module.write_text("import os\n\ndef f():\n    import numpy.linalg\n    from rclpy.node import Node\n")
    assert _keys("pkg", [module]) == {"python3-numpy", "rclpy"}
