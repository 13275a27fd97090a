"""Start real executables the way `ros2 run` finds them, and always reap them."""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any


def resolve_executable(package: str, executable: str) -> Path:
    """Path of `executable` of `package` as `ros2 run` resolves it: prefix/lib/<pkg>/<exe>."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / executable
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"no executable '{executable}' in package '{package}' ({path})")
    return path


class ChildProcesses:
    """Owns the processes a test (or the demo) starts; `reap()` stops every one still running.

    Each child gets its own process group, so that its own children stop with it, and writes
    stdout and stderr to a temporary file (a pipe nobody reads would block a chatty child);
    `output(proc)` reads it.
    """

    def __init__(self) -> None:
        self._procs: list[tuple[subprocess.Popen[bytes], IO[bytes]]] = []

    def start(self, argv: Sequence[str | os.PathLike[str]], **popen: Any) -> subprocess.Popen[bytes]:
        log = tempfile.TemporaryFile()
        proc = subprocess.Popen([os.fspath(a) for a in argv], stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True, **popen)
        self._procs.append((proc, log))
        return proc

    def run_ros(self, package: str, executable: str, *args: str, **popen: Any) -> subprocess.Popen[bytes]:
        return self.start([resolve_executable(package, executable), *args], **popen)

    def output(self, proc: subprocess.Popen[bytes]) -> str:
        """Everything `proc` has written so far."""
        for p, log in self._procs:
            if p is proc:
                log.seek(0)
                return log.read().decode(errors="replace")
        raise ValueError(f"process {proc.pid} was not started here")

    @staticmethod
    def stop(proc: subprocess.Popen[bytes], sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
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
        for proc, log in self._procs:
            self.stop(proc)
            log.close()
        self._procs.clear()
