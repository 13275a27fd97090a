"""Process supervision with real child processes: groups, escalation, reaping, output, echo."""

from __future__ import annotations

import io
import os
import signal
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ros_sugar.testing import wait_for
from ros_sugar_monitor.processes import ProcessSupervisor, group_members

# `-S`: no site, so no .pth hook re-executing the child (a plain, quick interpreter)
PY = [sys.executable, "-S", "-c"]

IGNORE_INT_TERM = "import signal; [signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)]; "

STUBBORN = IGNORE_INT_TERM + "print('gc ready', flush=True); import time; time.sleep(600)"
# the child starts a grandchild that ignores SIGINT and SIGTERM, says its pid, then runs {code}
PARENT_OF_STUBBORN = textwrap.dedent(f"""
    import subprocess, sys, time
    gc = subprocess.Popen([sys.executable, "-S", "-c", {STUBBORN!r}])
    print("gc", gc.pid, flush=True)
    {{code}}
""")


def _gone(pgid: int) -> bool:
    """No process at all (zombies included) is left in group `pgid`."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


def _pid_exists(pid: int) -> bool:
    return Path(f"/proc/{pid}").exists()


def _grandchild(proc_output: str) -> int:
    return int(next(line.split()[1] for line in proc_output.splitlines() if line.startswith("gc ")))


def test_stop_sends_sigint_and_leaves_nothing(processes: ProcessSupervisor) -> None:
    """A child that honours SIGINT ends by it; afterwards its group is empty and its pid reaped."""
    proc = processes.start(["sleep", "600"])
    assert proc.poll() is None and proc.pgid == proc.pid and os.getpgid(proc.pid) == proc.pid
    assert os.getsid(proc.pid) == proc.pid  # a session of its own: a terminal's Ctrl-C reaches only us
    assert proc.stop() == -signal.SIGINT
    assert _gone(proc.pgid) and not _pid_exists(proc.pid)
    assert proc.stop() == -signal.SIGINT  # idempotent


def test_child_ignoring_sigterm_is_killed_at_the_deadline(processes: ProcessSupervisor) -> None:
    """SIGTERM ignored: SIGKILL of the group after `timeout`, not before, and not much later."""
    proc = processes.start([*PY, IGNORE_INT_TERM + "print('ready', flush=True); import time; time.sleep(600)"])
    wait_for(lambda: "ready" in proc.output(), 20.0, what="the child to ignore SIGTERM")
    began = time.monotonic()
    code = proc.stop(signal.SIGTERM, timeout=0.5)
    took = time.monotonic() - began
    assert code == -signal.SIGKILL
    assert 0.5 <= took < 5.0, took
    assert _gone(proc.pgid)


def test_a_stopped_child_gets_sigkill_at_once_whatever_was_asked(processes: ProcessSupervisor) -> None:
    """SIGSTOP: the child would handle no SIGTERM; stop(SIGTERM, timeout=60) kills it at once, not after 60 s."""
    proc = processes.start(["sleep", "600"])
    os.kill(proc.pid, signal.SIGSTOP)
    wait_for(proc.frozen, 10.0, what="the child stopped")
    began = time.monotonic()
    code = proc.stop(signal.SIGTERM, timeout=60.0)
    assert code == -signal.SIGKILL and time.monotonic() - began < 10.0
    assert _gone(proc.pgid) and not proc.frozen()


def test_stubborn_grandchild_is_killed_and_reaped(processes: ProcessSupervisor) -> None:
    """The child dies on SIGINT, its grandchild ignores it: after stop no process of the group
    survives, not even as a zombie (the supervisor adopted and reaped it)."""
    proc = processes.start([*PY, PARENT_OF_STUBBORN.format(code="time.sleep(600)")])
    wait_for(lambda: "gc ready" in proc.output(), 20.0, what="the grandchild to start")
    gc = _grandchild(proc.output())
    assert os.getpgid(gc) == proc.pgid
    assert processes.adopts_orphans
    proc.stop(signal.SIGINT, timeout=0.5)
    assert _gone(proc.pgid), group_members(proc.pgid)
    assert not _pid_exists(gc) and not _pid_exists(proc.pid)


def test_leftovers_of_a_child_that_exited_are_stopped(processes: ProcessSupervisor) -> None:
    """A child that exits by itself (code 3) leaving a grandchild: stop() still empties the group
    and returns the child's own code."""
    proc = processes.start([*PY, PARENT_OF_STUBBORN.format(code="sys.exit(3)")])
    assert proc.wait(timeout=20.0) == 3
    wait_for(lambda: "gc ready" in proc.output(), 20.0, what="the grandchild to start")
    gc = _grandchild(proc.output())
    assert _pid_exists(gc) and not _gone(proc.pgid)
    assert proc.stop(timeout=0.5) == 3
    assert _gone(proc.pgid) and not _pid_exists(gc)


def test_exit_is_observed_without_reaping(processes: ProcessSupervisor) -> None:
    """wait()/returncode see the exit but keep the pid reserved (a zombie) until stop() reaps it."""
    proc = processes.start(["sh", "-c", "exit 7"])
    assert proc.wait(timeout=20.0) == 7 and proc.returncode == 7
    assert Path(f"/proc/{proc.pid}/stat").read_text().split(") ")[1][0] == "Z"
    assert proc.stop() == 7
    assert not _pid_exists(proc.pid)


def test_wait_times_out_on_a_running_child(processes: ProcessSupervisor) -> None:
    """wait(timeout) returns None at the deadline and leaves the child running."""
    proc = processes.start(["sleep", "600"])
    began = time.monotonic()
    assert proc.wait(timeout=0.2) is None
    assert time.monotonic() - began >= 0.2
    assert proc.poll() is None


def test_output_goes_to_a_file_not_a_pipe(processes: ProcessSupervisor) -> None:
    """A child writing 1 MB (far beyond a pipe's 64 KB) to stdout and stderr is never blocked."""
    proc = processes.start([*PY, "import sys; sys.stdout.write('o' * 2**20); sys.stderr.write('e' * 2**20)"])
    assert proc.wait(timeout=20.0) == 0
    out = proc.output()
    assert out.count("o") == 2**20 and out.count("e") == 2**20


def test_echo_prefixes_every_line_with_the_name(processes: ProcessSupervisor) -> None:
    """With echo, each line (the last one without a newline too) is copied as '[name] line'."""
    sink = io.StringIO()
    proc = processes.start([*PY, "import sys; print('one'); print('two', file=sys.stderr, flush=True); "
                                 "sys.stdout.write('three')"], name="talker", echo=sink)
    assert proc.wait(timeout=20.0) == 0
    proc.stop()
    assert sink.getvalue() == "[talker] one\n[talker] two\n[talker] three\n"
    assert proc.output() == "one\ntwo\nthree"


def test_echo_streams_while_the_child_runs(processes: ProcessSupervisor) -> None:
    """Echoed lines appear while the child is still running, not only when it ends."""
    sink = io.StringIO()
    proc = processes.start([*PY, "print('hello', flush=True); import time; time.sleep(600)"], name="c", echo=sink)
    wait_for(lambda: sink.getvalue() == "[c] hello\n", 20.0, what="the echoed line")
    assert proc.poll() is None


def test_stop_all_stops_every_child_and_removes_logs() -> None:
    """Leaving the supervisor's block stops and reaps every child and removes their temporary logs."""
    with ProcessSupervisor() as supervisor:
        procs = [supervisor.start(["sleep", "600"]) for _ in range(3)]
        logs = [p.log_path for p in procs]
        assert all(log.exists() for log in logs)
    assert supervisor.processes == []
    assert all(_gone(p.pgid) for p in procs)
    assert not any(log.exists() for log in logs)


def test_a_given_log_file_is_kept(tmp_path: Path) -> None:
    """A log_path chosen by the caller receives the output and stays after stop_all."""
    log = tmp_path / "child.log"
    with ProcessSupervisor() as supervisor:
        proc = supervisor.start(["echo", "kept"], log_path=log)
        assert proc.wait(timeout=20.0) == 0
    assert log.read_text() == "kept\n"


def test_parent_exception_leaves_no_process(processes: ProcessSupervisor) -> None:
    """A parent that raises inside ``with ProcessSupervisor()`` still stops its children on the way out."""
    script = textwrap.dedent("""
        from ros_sugar_monitor.processes import ProcessSupervisor
        with ProcessSupervisor() as supervisor:
            child = supervisor.start(["sleep", "600"])
            print("child", child.pgid, flush=True)
            raise RuntimeError("boom")
    """)
    parent = processes.start([sys.executable, "-c", script])
    assert parent.wait(timeout=30.0) == 1
    out = parent.output()
    assert "RuntimeError: boom" in out, out
    pgid = int(next(line.split()[1] for line in out.splitlines() if line.startswith("child ")))
    assert _gone(pgid), group_members(pgid)


def test_empty_argv_is_refused(processes: ProcessSupervisor) -> None:
    """start([]) raises ValueError and starts nothing."""
    with pytest.raises(ValueError, match="empty argv"):
        processes.start([])
    assert processes.processes == []


def test_stop_all_signals_each_child_once(tmp_path: Path) -> None:
    """stop_all signals every child (all before waiting for any), each only once: a child that takes
    a while to clean up on SIGINT is not interrupted by a second one."""
    slow = ("import signal, sys, time\n"
            "def bye(*_):\n"
            "    signal.signal(signal.SIGINT, lambda *_: (print('again', flush=True), sys.exit(9)))\n"
            "    time.sleep(0.3); print('clean', flush=True); sys.exit(0)\n"
            "signal.signal(signal.SIGINT, bye); print('ready', flush=True); time.sleep(600)\n")
    with ProcessSupervisor() as supervisor:
        procs = [supervisor.start([*PY, slow], log_path=tmp_path / f"{i}.log") for i in range(2)]
        wait_for(lambda: all("ready" in p.output() for p in procs), 20.0, what="the children's SIGINT handlers")
        supervisor.stop_all()
        assert [p.returncode for p in procs] == [0, 0], [p.output() for p in procs]
        assert all("again" not in p.output() and "clean" in p.output() for p in procs)
