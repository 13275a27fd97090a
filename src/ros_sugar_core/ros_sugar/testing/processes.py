"""Start real executables the way `ros2 run` finds them, and always reap them."""

from __future__ import annotations

import os
import signal
import subprocess
from collections.abc import Sequence
from pathlib import Path


def resolve_executable(package: str, executable: str) -> Path:
    """Path of `executable` of `package` as `ros2 run` resolves it: prefix/lib/<pkg>/<exe>."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / executable
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"no executable '{executable}' in package '{package}' ({path})")
    return path


class ChildProcesses:
    """Owns the processes a test starts; `reap()` stops every one still running.

    Each child gets its own process group, so a child's own children are stopped with it.
    """

    def __init__(self) -> None:
        self._procs: list[subprocess.Popen[str]] = []

    def start(self, argv: Sequence[str | os.PathLike[str]], **popen: object) -> subprocess.Popen[str]:
        proc: subprocess.Popen[str] = subprocess.Popen(  # type: ignore[call-overload]
            [os.fspath(a) for a in argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            **popen,
        )
        self._procs.append(proc)
        return proc

    def run_ros(self, package: str, executable: str, *args: str, **popen: object) -> subprocess.Popen[str]:
        return self.start([resolve_executable(package, executable), *args], **popen)

    @staticmethod
    def stop(proc: subprocess.Popen[str], sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send `sig` to the child's group, wait up to `timeout`, then SIGKILL. Returns the exit code."""
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        return proc.returncode

    def reap(self) -> None:
        for proc in self._procs:
            self.stop(proc)
            if proc.stdout is not None:
                proc.stdout.close()
        self._procs.clear()
