"""Process supervision: start executables, prefix their logs, stop them, reap everything.

- `resolve_executable(pkg, exe)`: the file `ros2 run pkg exe` runs (``<prefix>/lib/<pkg>/<exe>``,
  prefix from the ament index).
- `ProcessSupervisor` starts children and owns them: each one in a session (and process group)
  of its own, stdout and stderr to a file (never a pipe nobody reads), optionally echoed line by
  line to our stdout as ``[name] line`` by a reader thread. ``with ProcessSupervisor() as s:``
  stops every child when the block ends, exception or not.
- `ManagedProcess.stop(sig, timeout)`: `sig` (SIGINT by default) to the child's whole group; what
  is still alive at the deadline gets SIGKILL. The group is then empty and reaped: the child, and
  its own children, which the supervisor's process adopts as a child subreaper (Linux), so that
  they do not linger as zombies under an init that does not reap them.
- `ManagedProcess.frozen()`: the child is stopped (SIGSTOP, a debugger): it cannot handle SIGINT or
  SIGTERM, so `stop` sends it SIGKILL at once, whatever signal it was asked for.
- `RespawnPolicy` / `Respawn`: when to start a crashed process again (exponential back-off, a
  budget of consecutive crashes, reset by a run that lasted). Every exit the caller did not ask
  for is a crash, exit code 0 included (an outside SIGTERM ends a ROS node with 0). Pure: time is
  passed in, the caller starts the process; driven by the Launcher, tested with a fake clock.

Not covered: a parent killed by SIGKILL cannot stop anything (its children live on in their
own sessions), nor can a grandchild that moved to a session of its own.
"""

from __future__ import annotations

import ctypes
import enum
import logging
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TextIO

import attrs

from ros_sugar.core import Backoff
from ros_sugar.errors import InvalidConfig, SugarError
from ros_sugar.limits import MAX_SECONDS, finite_real

__all__ = ["ExecutableNotFound", "ManagedProcess", "ProcessSupervisor", "Respawn", "RespawnPolicy",
           "group_members", "resolve_executable"]

_log = logging.getLogger(__name__)
_PR_SET_CHILD_SUBREAPER = 36
_POLL = 0.01  # seconds between looks at /proc while a group empties


class ExecutableNotFound(SugarError, FileNotFoundError):
    """No executable of that name in that package, where `ros2 run` looks."""


def resolve_executable(package: str, executable: str) -> Path:
    """Path of `executable` of `package` as `ros2 run` resolves it: prefix/lib/<pkg>/<exe>."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise ExecutableNotFound(f"no package '{package}' in the ament index "
                                 f"(AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r})") from None
    path = Path(prefix) / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise ExecutableNotFound(f"no executable '{executable}' in package '{package}' ({path})")
    return path


def proc_table() -> list[tuple[int, int, int, str]]:
    """(pid, parent pid, process group, state) of every process now, zombies included (Linux /proc)."""
    table = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat", "rb") as f:
                stat = f.read().decode(errors="replace")
        except OSError:
            continue  # it ended meanwhile
        fields = stat[stat.rfind(")") + 2:].split()  # after "pid (comm) ": state ppid pgrp ...
        table.append((int(entry.name), int(fields[1]), int(fields[2]), fields[0]))
    return table


def group_members(pgid: int) -> list[tuple[int, int, str]]:
    """(pid, parent pid, state) of every process in process group `pgid`, zombies included (Linux /proc)."""
    return [(pid, ppid, state) for pid, ppid, group, state in proc_table() if group == pgid]


def _become_subreaper() -> bool:
    """Make this process adopt its orphaned descendants (Linux); False where that is not possible."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return bool(libc.prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False


def _wait_until(predicate: Callable[[], bool], deadline: float) -> bool:
    """Poll `predicate` until it holds (True) or `deadline` (time.monotonic) passes (False)."""
    while not predicate():
        if time.monotonic() >= deadline:
            return False
        time.sleep(_POLL)
    return True


class _Echo:
    """Reader thread: copies complete lines of a log file to `out` as ``[name] line``, until closed."""

    def __init__(self, path: Path, prefix: str, out: TextIO) -> None:
        self._path, self._prefix, self._out = path, prefix, out
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"sugar-echo-{prefix.strip()}", daemon=True)
        self._thread.start()

    def _write(self, lines: list[bytes]) -> None:
        if lines:
            self._out.write("".join(f"{self._prefix}{line.decode(errors='replace')}\n" for line in lines))
            self._out.flush()

    def _run(self) -> None:
        pending = b""
        with open(self._path, "rb") as f:
            while True:
                chunk = f.read(65536)
                if chunk:
                    *lines, pending = (pending + chunk).split(b"\n")
                    self._write(lines)
                elif self._closing.wait(0.05):
                    rest = pending + f.read()  # what was written before close
                    self._write([line for line in rest.split(b"\n") if line] if rest else [])
                    return

    def close(self, timeout: float = 2.0) -> None:
        self._closing.set()
        self._thread.join(timeout)


PARENT_PID_ENV = "SUGAR_PARENT_PID"
"""Set in every child's environment to the supervisor's pid; Sugar's executables exit once that
process is no longer their parent (it died: a kill -9 leaves no orphans running)."""


class ManagedProcess:
    """One child started by a `ProcessSupervisor`: its own session and process group, output to a file.

    `returncode`, `poll()` and `wait()` observe the exit without reaping, so the child's pid (and
    with it its process-group id) stays reserved until `stop()` has emptied the group.
    """

    def __init__(self, argv: Sequence[str], *, name: str, log_path: Path, owns_log: bool, echo: TextIO | None,
                 env: Mapping[str, str] | None, cwd: str | os.PathLike[str] | None) -> None:
        self.name = name
        self.argv = tuple(argv)
        self.log_path = log_path
        self._owns_log = owns_log
        self._lock = threading.Lock()
        self._reaped: int | None = None
        self._sent: set[int] = set()  # signals the group was sent (stop() does not repeat one)
        # the child learns who supervises it, so that it can exit when its supervisor is killed -9
        child_env = {**(os.environ if env is None else env), PARENT_PID_ENV: str(os.getpid())}
        with open(log_path, "ab") as log:  # O_APPEND: readers have offsets of their own
            self._popen = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                           start_new_session=True, env=child_env, cwd=cwd)
        self.pid = self._popen.pid
        self.pgid = self.pid  # start_new_session: the child leads a group of its own
        self.started_at = time.monotonic()
        self._echo = _Echo(log_path, f"[{name}] ", echo) if echo is not None else None

    def __repr__(self) -> str:
        return f"<ManagedProcess '{self.name}' pid={self.pid} returncode={self.returncode}>"

    @property
    def returncode(self) -> int | None:
        """The exit code (negative: killed by that signal), None while it runs. Does not reap."""
        if self._reaped is not None:
            return self._reaped
        try:
            info = os.waitid(os.P_PID, self.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        except ChildProcessError:  # reaped meanwhile by stop()
            return self._reaped
        if info is None:
            return None
        return info.si_status if info.si_code == os.CLD_EXITED else -info.si_status

    def poll(self) -> int | None:
        """Same as `returncode`: None while the child runs."""
        return self.returncode

    def wait(self, timeout: float | None = None) -> int | None:
        """Wait up to `timeout` seconds (None: for ever) for the child to exit; its code, or None if it runs on."""
        if self.returncode is not None:
            return self.returncode
        try:
            fd = os.pidfd_open(self.pid)
        except (AttributeError, OSError):  # no pidfd here: poll
            deadline = float("inf") if timeout is None else time.monotonic() + timeout
            _wait_until(lambda: self.returncode is not None, deadline)
            return self.returncode
        try:
            select.select([fd], [], [], timeout)
        finally:
            os.close(fd)
        return self.returncode

    def output(self) -> str:
        """Everything the child has written so far (stdout and stderr, interleaved)."""
        return self.log_path.read_bytes().decode(errors="replace")

    def _alive(self) -> list[int]:
        return [pid for pid, _ppid, state in group_members(self.pgid) if state not in ("Z", "X")]

    def _reap_adopted(self) -> None:
        """Reap the zombies of the group that are our children (adopted grandchildren)."""
        for pid, ppid, state in group_members(self.pgid):
            if pid != self.pid and ppid == os.getpid() and state in ("Z", "X"):
                try:
                    os.waitpid(pid, 0)
                except ChildProcessError:
                    pass

    def frozen(self) -> bool:
        """True while the child is stopped (state T: SIGSTOP, or traced): it handles no signal but SIGKILL."""
        if self._reaped is not None:
            return False
        try:
            with open(f"/proc/{self.pid}/stat", "rb") as f:
                stat = f.read().decode(errors="replace")
        except OSError:
            return False
        return stat[stat.rfind(")") + 2:][:1] in ("T", "t")

    def send_signal(self, sig: int) -> None:
        """Send `sig` to the child's whole process group (nothing if the group is gone, or reaped: its id
        may belong to another group by now)."""
        if self._reaped is not None:
            return
        self._sent.add(sig)
        try:
            os.killpg(self.pgid, sig)
        except ProcessLookupError:
            pass

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0, kill_timeout: float = 5.0, *,
             term_timeout: float = 0.0) -> int:
        """Stop the child and everything in its process group; return the child's exit code.

        `sig` goes to the whole group (also when the child had already exited, for what it left
        behind), SIGKILL at once to a stopped child (`frozen`: it would handle nothing else); whatever
        is still alive after `timeout` seconds gets SIGTERM and `term_timeout` seconds more if
        `term_timeout` > 0, then SIGKILL. Then the child and the group's adopted members are reaped.
        Calling it again returns the same code.
        """
        with self._lock:
            if self._reaped is not None:
                return self._reaped
            try:
                deadline = time.monotonic() + timeout
                if self.frozen():
                    sig = signal.SIGKILL
                if self._alive():
                    if sig not in self._sent:  # a second SIGINT would interrupt the child's own clean-up
                        self.send_signal(sig)
                    gone = _wait_until(lambda: not self._alive(), deadline)
                    if not gone and term_timeout > 0 and sig not in (signal.SIGTERM, signal.SIGKILL):
                        _log.warning("process '%s' (pid %d): still running %.1f s after %s: SIGTERM", self.name,
                                     self.pid, timeout, signal.Signals(sig).name)
                        self.send_signal(signal.SIGTERM)
                        sig, timeout = signal.SIGTERM, term_timeout
                        gone = _wait_until(lambda: not self._alive(), time.monotonic() + term_timeout)
                    if not gone:
                        _log.warning("process '%s' (pid %d): group still alive %.1f s after %s: SIGKILL",
                                     self.name, self.pid, timeout, signal.Signals(sig).name)
                        self.send_signal(signal.SIGKILL)
                        _wait_until(lambda: not self._alive(), time.monotonic() + kill_timeout)
            finally:
                if self._alive():  # an interrupted stop still leaves nothing behind
                    self.send_signal(signal.SIGKILL)
                self._reaped = self._popen.wait()
                self._reap_adopted()
                if self._echo is not None:
                    self._echo.close()
            return self._reaped


class ProcessSupervisor:
    """Starts child processes and owns them; `stop_all()` (or leaving ``with``) stops and reaps every one.

    `adopt_orphans` makes this process a child subreaper (a process-wide Linux attribute, kept
    for the life of the process), so that a child's own children are reaped here when it dies.
    """

    def __init__(self, *, log_dir: str | os.PathLike[str] | None = None, adopt_orphans: bool = True) -> None:
        self._log_dir = Path(log_dir) if log_dir is not None else None
        self._lock = threading.Lock()
        self.processes: list[ManagedProcess] = []
        self.adopts_orphans = _become_subreaper() if adopt_orphans else False

    def start(self, argv: Sequence[str | os.PathLike[str]], *, name: str | None = None, echo: bool | TextIO = False,
              log_path: str | os.PathLike[str] | None = None, env: Mapping[str, str] | None = None,
              cwd: str | os.PathLike[str] | None = None) -> ManagedProcess:
        """Start `argv`. Output goes to `log_path` (default: a temporary file, removed by `stop_all`);
        `echo` (True: our stdout, or a text stream) also copies each line there as ``[name] line``."""
        args = [os.fspath(a) for a in argv]
        if not args:
            raise ValueError("ProcessSupervisor.start: empty argv")
        name = name or Path(args[0]).name
        if log_path is None:
            fd, tmp = tempfile.mkstemp(prefix=f"sugar-{name}-", suffix=".log", dir=self._log_dir)
            os.close(fd)
            path, owns = Path(tmp), True
        else:
            path, owns = Path(log_path), False
        out: TextIO | None = sys.stdout if echo is True else None if echo is False else echo
        try:
            proc = ManagedProcess(args, name=name, log_path=path, owns_log=owns, echo=out, env=env, cwd=cwd)
        except BaseException:
            if owns:
                path.unlink(missing_ok=True)
            raise
        with self._lock:
            self.processes.append(proc)
        _log.info("started process '%s' (pid %d): %s", name, proc.pid, " ".join(args))
        return proc

    def run_ros(self, package: str, executable: str, *args: str, name: str | None = None,
                echo: bool | TextIO = False, log_path: str | os.PathLike[str] | None = None,
                env: Mapping[str, str] | None = None) -> ManagedProcess:
        """Start `executable` of `package` as ``ros2 run package executable args...`` would."""
        return self.start([resolve_executable(package, executable), *args], name=name or executable, echo=echo,
                          log_path=log_path, env=env)

    def stop_all(self, sig: int = signal.SIGINT, timeout: float = 10.0, *, term_timeout: float = 0.0) -> None:
        """Stop every child and reap them: all signalled at once (a frozen one SIGKILL), then each stopped
        by `ManagedProcess.stop` in parallel (SIGTERM after `timeout` if `term_timeout`, then SIGKILL)."""
        with self._lock:
            procs, self.processes = list(reversed(self.processes)), []
        for proc in procs:
            if proc.returncode is None:
                proc.send_signal(signal.SIGKILL if proc.frozen() else sig)

        def stop(proc: ManagedProcess) -> None:
            try:
                proc.stop(sig, timeout, term_timeout=term_timeout)
            finally:
                if proc._owns_log:
                    proc.log_path.unlink(missing_ok=True)

        threads = [threading.Thread(target=stop, args=(p,), name=f"sugar-stop-{p.name}") for p in procs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()

    def __enter__(self) -> ProcessSupervisor:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop_all()


# --- respawn policy: pure, time passed in -----------------------------------------------------------

def _retries(_inst: object, _attribute: object, value: object) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
        raise InvalidConfig(f"RespawnPolicy.max_retries must be an int >= 0 or None (forever), got {value!r}")


def _non_negative(_inst: object, attribute: attrs.Attribute[float], value: object) -> None:
    number = finite_real(value)
    if number is None or not 0 <= number <= MAX_SECONDS:
        raise InvalidConfig(f"RespawnPolicy.{attribute.name} must be a finite number of seconds >= 0, "
                            f"got {value!r:.60}")


def _backoff(_inst: object, _attribute: object, value: object) -> None:
    if not isinstance(value, Backoff):
        raise InvalidConfig(f"RespawnPolicy.backoff must be a Backoff, got {value!r:.60} ({type(value).__name__})")


@attrs.frozen
class RespawnPolicy:
    """Respawn a process that exits without being asked (a crash, whatever its exit code) up to
    `max_retries` times in a row (None: forever), waiting ``backoff.delay(k)`` before the k-th respawn,
    so the waits of a crash loop grow; a run that lasted `stable_after` seconds counts as recovered and
    resets the count (nothing else does)."""

    max_retries: int | None = attrs.field(default=3, validator=_retries)
    backoff: Backoff = attrs.field(factory=lambda: Backoff(initial=0.5, factor=2.0, max_delay=10.0),
                                   validator=_backoff)
    stable_after: float = attrs.field(default=10.0, validator=_non_negative)


class RespawnState(enum.Enum):
    IDLE = "idle"            # not started yet
    RUNNING = "running"
    WAITING = "waiting"      # crashed; respawn at `respawn_at`
    GAVE_UP = "gave_up"      # crashed more often than the policy allows
    FINISHED = "finished"    # stopped on purpose: never respawned


class Respawn:
    """Whether and when to start one process again. Pure: the caller starts it and passes the time.

    Call `started(now)` when it starts, `exited(code, now)` when it exits by itself, `stopped()`
    when it is stopped on purpose; when `due(now)` is True, start it again (then `started`).
    """

    def __init__(self, policy: RespawnPolicy | None = None) -> None:
        self.policy = policy or RespawnPolicy()
        self.state = RespawnState.IDLE
        self.crashes = 0          # consecutive crashes (reset by a run that lasted)
        self.respawns = 0         # respawns over the whole life
        self.respawn_at: float | None = None
        self._since = 0.0

    def started(self, now: float) -> None:
        if self.state is RespawnState.WAITING:
            self.respawns += 1
        self.state, self.respawn_at, self._since = RespawnState.RUNNING, None, now

    def exited(self, code: int, now: float) -> float | None:
        """Report an exit the caller did not ask for (a crash, `code` 0 included: nobody asked it to end);
        returns when to respawn, or None when the budget is spent (given up)."""
        if self.state is not RespawnState.RUNNING:
            raise RuntimeError(f"Respawn.exited() in state {self.state.value}: call started() first")
        if now - self._since >= self.policy.stable_after:
            self.crashes = 0
        self.crashes += 1
        limit = self.policy.max_retries
        if limit is not None and self.crashes > limit:
            self.state = RespawnState.GAVE_UP
            return None
        self.state = RespawnState.WAITING
        self.respawn_at = now + self.policy.backoff.delay(self.crashes)
        return self.respawn_at

    def requested(self, now: float) -> bool:
        """A respawn asked from outside (the Monitor, a ``respawn`` action) of the running process: True when
        the budget allows it, and then the caller replaces the process (and calls `started`). It counts like
        a crash: at most `max_retries` in a row, the count reset by a run that lasted `stable_after`."""
        if self.state is not RespawnState.RUNNING:
            return False
        if now - self._since >= self.policy.stable_after:
            self.crashes = 0
        if self.policy.max_retries is not None and self.crashes >= self.policy.max_retries:
            return False
        self.crashes += 1
        self.respawns += 1
        return True

    @property
    def stable_at(self) -> float | None:
        """When the running process, started after a crash, will have run `stable_after` (its recovery
        holds then: see `settled`); None when no crash is counted or it is not running."""
        if self.state is not RespawnState.RUNNING or self.crashes == 0:
            return None
        return self._since + self.policy.stable_after

    def settled(self, now: float) -> bool:
        """True once (the first call at or after `stable_at`): the run lasted, the crash count is reset."""
        at = self.stable_at
        if at is None or now < at:
            return False
        self.crashes = 0
        return True

    def stopped(self) -> None:
        """It was stopped on purpose (or the respawn is cancelled): it is not started again."""
        self.state, self.respawn_at = RespawnState.FINISHED, None

    def due(self, now: float) -> bool:
        """True when the process should be started again now."""
        return self.state is RespawnState.WAITING and self.respawn_at is not None and now >= self.respawn_at

    @property
    def gave_up(self) -> bool:
        return self.state is RespawnState.GAVE_UP


def wait_exit_or_wake(procs: Iterable[ManagedProcess], wake_fd: int, at: float | None) -> None:
    """Block until one of `procs` exits, `wake_fd` is readable (drained), or the monotonic time `at` (None:
    no deadline): a supervisor's watch loop waits on this one call."""
    fds: list[int] = []
    try:
        for proc in procs:
            if proc.poll() is None:
                fds.append(os.pidfd_open(proc.pid))
        timeout = max(0.0, at - time.monotonic()) if at is not None else None
        ready, _, _ = select.select([wake_fd, *fds], [], [], timeout)
    finally:
        for fd in fds:
            os.close(fd)
    if wake_fd in ready:
        os.read(wake_fd, 4096)
