"""What every bench section shares: the figure rows, percentiles, the ROS environment, an observer node.

A figure is a dict {"section", "figure", "value", "baseline", "unit", "ratio", "target", "met"}:
`value` is Sugar's, `baseline` the floor measured in the same run, `ratio` value / baseline.
`target` says what was asked ("" when nothing is: the figure is reported, not judged).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import math
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any

from ros_sugar_monitor.processes import proc_table

BENCH_DIR = Path(__file__).resolve().parent
WAIT = 30.0  # seconds for anything that involves DDS discovery or a process start, on a loaded 2-core machine

Figure = dict[str, Any]


def figure(section: str, name: str, value: float, baseline: float, unit: str, *,
           ratio_at_most: float | None = None, ratio_at_least: float | None = None,
           value_below: float | None = None, value_at_least: float | None = None, target: str | None = None,
           met: bool | None = None) -> Figure:
    """One row. The target is on the ratio or on the value (the issue states some targets as absolutes)."""
    ratio = value / baseline if baseline else math.inf
    checks: list[tuple[str, bool]] = []
    if ratio_at_most is not None:
        checks.append((f"ratio <= {ratio_at_most:g}x", ratio <= ratio_at_most))
    if ratio_at_least is not None:
        checks.append((f"ratio >= {ratio_at_least:g}", ratio >= ratio_at_least))
    if value_below is not None:
        checks.append((f"< {value_below:g} {unit}", value < value_below))
    if value_at_least is not None:
        checks.append((f">= {value_at_least:g} {unit}", value >= value_at_least))
    text = target if target is not None else ", ".join(c[0] for c in checks)
    ok = met if met is not None else all(c[1] for c in checks)
    return {"section": section, "figure": name, "value": float(value), "baseline": float(baseline), "unit": unit,
            "ratio": float(ratio) if math.isfinite(ratio) else -1.0, "target": text, "met": bool(ok)}


def runs() -> int:
    """How many times a noisy section repeats its measurement ($SUGAR_BENCH_RUNS, default 3): the machine is
    shared, so one run says little; `median_figures` keeps the median one of each figure."""
    value = os.environ.get("SUGAR_BENCH_RUNS", "3")
    return max(1, int(value)) if value.isdigit() else 3


def median_figures(repeats: Sequence[Sequence[Figure]]) -> list[Figure]:
    """Figure i of each repeat (same order in each): the one of median ratio, whole (its value, its own run's
    baseline, its label), with "median of N runs" added to its name when N > 1."""
    out = []
    for same in zip(*repeats, strict=True):
        ordered = sorted(same, key=lambda f: f["ratio"] if f["ratio"] >= 0 else math.inf)
        chosen = dict(ordered[(len(ordered) - 1) // 2])
        if len(same) > 1:
            chosen["figure"] += f" [median of {len(same)} runs]"
        out.append(chosen)
    return out


def percentile(samples: Sequence[float], q: float) -> float:
    """The q-quantile (0..1) of `samples`, nearest rank."""
    ordered = sorted(samples)
    if not ordered:
        return math.nan
    if q == 0.5:
        return float(statistics.median(ordered))
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q * len(ordered)) - 1))]


# --- the ROS environment of a run ------------------------------------------------------------------
_domain_lock: IO[str] | None = None


def ros_environment() -> int:
    """A ROS_DOMAIN_ID for this run (the caller's, else one no Sugar test session holds), discovery on
    localhost, and bench/ on the children's PYTHONPATH (they import `_recipe`). Returns the domain."""
    global _domain_lock
    if "ROS_DOMAIN_ID" not in os.environ:
        start = os.getpid() % 100
        for offset in range(101):  # the same flock per id as ros_sugar.testing.fixtures
            domain = 1 + (start + offset) % 101
            lock = open(Path(os.environ.get("TMPDIR", "/tmp")) / f"ros_sugar_domain_{domain}.lock", "w")
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                lock.close()
                continue
            _domain_lock = lock
            os.environ["ROS_DOMAIN_ID"] = str(domain)
            break
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if str(BENCH_DIR) not in paths:
        os.environ["PYTHONPATH"] = os.pathsep.join([str(BENCH_DIR), *paths])
    if str(BENCH_DIR) not in sys.path:
        sys.path.insert(0, str(BENCH_DIR))
    return int(os.environ["ROS_DOMAIN_ID"])


@contextlib.contextmanager
def children_logged(what: str) -> Iterator[Path]:
    """The Launcher echoes its children's lines to sys.stdout: send them to a file while `what` runs
    (the bench's own output stays a table). On an error, the file's last lines are printed. The file is
    removed afterwards, unless $SUGAR_BENCH_LOGS names a directory to keep it in."""
    keep = os.environ.get("SUGAR_BENCH_LOGS")
    fd, name = tempfile.mkstemp(prefix=f"sugar-bench-{what}-", suffix=".log", dir=keep or None)
    path = Path(name)
    saved = sys.stdout
    with os.fdopen(fd, "w", buffering=1) as log:
        sys.stdout = log
        try:
            yield path
        except BaseException:
            sys.stdout = saved
            log.flush()
            tail = path.read_text(errors="replace").splitlines()[-30:]
            print(f"--- last lines of the children of '{what}' ({path}):", *tail, sep="\n", file=sys.stderr)
            raise
        finally:
            sys.stdout = saved
    if not keep:
        path.unlink(missing_ok=True)


# --- processes -------------------------------------------------------------------------------------
def rss_kib(pid: int) -> int:
    """Resident memory of one process (KiB), 0 if it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def system_cpu_seconds() -> float:
    """CPU seconds (user + system) used so far by this process, its reaped children (os.times) and its
    children not reaped yet (/proc/<pid>/stat utime + stime): the delta of two reads is what the
    whole system under this process used in between, processes started and ended meanwhile included."""
    times = os.times()
    total = times.user + times.system + times.children_user + times.children_system
    tick = os.sysconf("SC_CLK_TCK")
    me = os.getpid()
    for pid, parent, _group, _state in proc_table():
        if parent != me:
            continue
        try:
            with open(f"/proc/{pid}/stat", "rb") as f:
                stat = f.read().decode(errors="replace")
        except OSError:
            continue  # reaped meanwhile: os.times() has it next time
        fields = stat[stat.rfind(")") + 2:].split()  # fields[11], fields[12]: utime, stime (ticks)
        total += (int(fields[11]) + int(fields[12])) / tick
    return total


def descendants(pid: int) -> list[int]:
    """Every live descendant of `pid` (any session), read from /proc."""
    parents: dict[int, list[int]] = {}
    for child, parent, _, state in proc_table():
        if state not in ("Z", "X"):
            parents.setdefault(parent, []).append(child)
    found, todo = [], [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def pss_kib(pid: int) -> int:
    """Proportional set size of one process (KiB: its pages, shared ones divided among their sharers), 0 if gone."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as f:
            for line in f:
                if line.startswith("Pss:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def cpu_seconds(pid: int) -> float:
    """CPU seconds (user + system, every thread) process `pid` used so far; 0.0 if it is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read().decode(errors="replace")
    except OSError:
        return 0.0
    fields = stat[stat.rfind(")") + 2:].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def tree_rss_mib(pids: Sequence[int]) -> float:
    """RSS (MiB) of `pids` and all their descendants."""
    every = set(pids)
    for pid in pids:
        every.update(descendants(pid))
    return sum(rss_kib(p) for p in every) / 1024


def paced(count: int, rate: float, send: Callable[[int], None]) -> float:
    """Call send(0..count-1) at `rate` Hz on a fixed schedule (no drift); the achieved rate."""
    period = 1.0 / rate
    began = time.monotonic()
    for i in range(count):
        due = began + i * period
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        send(i)
    took = time.monotonic() - began
    return count / took if took > 0 else math.inf


# --- an observer: a node of the bench's own, on a Context of its own -----------------------------------
class Observer:
    """The bench's node: publishers, get_state and execute_method calls with deadlines, /diagnostics."""

    def __init__(self, name: str = "sugar_bench") -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node

        from ros_sugar.testing import Spinning

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self._spin = Spinning(self.context, self.node)
        self._clients: dict[str, Any] = {}
        self.diagnostics: list[Any] = []

    def close(self) -> None:
        from rclpy.utilities import try_shutdown

        self._spin.close()
        self.node.destroy_node()
        try_shutdown(context=self.context)

    def __enter__(self) -> Observer:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def publisher(self, msg_type: Any, topic: str, depth: int = 100) -> Any:
        return self.node.create_publisher(msg_type, topic, depth)

    def wait_subscribed(self, pub: Any, count: int = 1) -> None:
        from ros_sugar.testing import wait_for

        wait_for(lambda: pub.get_subscription_count() >= count, WAIT,
                 what=f"{count} subscriber(s) of {pub.topic_name}")

    def service(self, srv_type: Any, name: str, request: Any, timeout: float = WAIT) -> Any:
        """Call `name` until a server answers or `timeout` (a client unmatched after 2 s is made anew)."""
        from ros_sugar.testing import wait_for

        deadline = time.monotonic() + timeout
        while True:
            client = self._clients.get(name)
            if client is None:
                client = self._clients[name] = self.node.create_client(srv_type, name)
            attempt = min(2.0, max(0.1, deadline - time.monotonic()))
            if client.wait_for_service(timeout_sec=attempt):
                future = client.call_async(request)
                try:
                    wait_for(future.done, min(2.0, max(0.1, deadline - time.monotonic())), what=name, poll=0.001)
                    return future.result()
                except TimeoutError:
                    client.remove_pending_request(future)
            else:
                self.node.destroy_client(self._clients.pop(name))
            if time.monotonic() >= deadline:
                raise TimeoutError(f"{name}: no answer in {timeout} s")

    def state(self, component: str, timeout: float = WAIT) -> str:
        from lifecycle_msgs.srv import GetState

        response = self.service(GetState, f"/{component}/get_state", GetState.Request(), timeout)
        return str(response.current_state.label)

    def call(self, component: str, method: str, timeout: float = WAIT, **kwargs: Any) -> Any:
        from ros_sugar_msgs.srv import ExecuteMethod

        request = ExecuteMethod.Request(name=method, kwargs_json=json.dumps(kwargs))
        response = self.service(ExecuteMethod, f"/{component}/execute_method", request, timeout)
        if not response.success:
            raise RuntimeError(f"{component}.{method}: {response.error_msg}")
        return json.loads(response.response_json)

    def watch_diagnostics(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)

    def monitor_counter(self, key: str, monitor: str = "monitor") -> int | None:
        """The latest value of `key` in the Monitor's own /diagnostics status (None: not heard yet)."""
        for array in reversed(list(self.diagnostics)):
            for status in array.status:
                if status.name == f"sugar/{monitor}":
                    values = {kv.key: kv.value for kv in status.values}
                    return int(values[key])
        return None

    def wait_monitor_counter(self, key: str, at_least: int, timeout: float = 3.0) -> int:
        """The Monitor's `key` once it is >= `at_least`, or its value at `timeout` (a loss is not an error)."""
        deadline = time.monotonic() + timeout
        seen = len(self.diagnostics)
        while True:
            value = self.monitor_counter(key)
            if value is not None and value >= at_least:
                return value
            if time.monotonic() >= deadline and len(self.diagnostics) > seen:
                return value or 0
            time.sleep(0.05)


class RawListener:
    """Raw rclpy across processes, the floor: a process (`_raw_listener.py`) that keeps (seq, monotonic
    time) of each std_msgs/Float64 on `topic`; `collect()` asks it (a message with data -1) for what it got."""

    def __init__(self, supervisor: Any, observer: Observer, topic: str, depth: int = 100) -> None:
        from std_msgs.msg import Float64

        self.topic = topic
        self.proc = supervisor.start([sys.executable, str(BENCH_DIR / "_raw_listener.py"), topic, str(depth)],
                                     name=f"raw{topic.replace('/', '_')}")
        self.pub = observer.publisher(Float64, topic, depth)
        self._msg = Float64
        self._dumps = 0
        observer.wait_subscribed(self.pub)
        self.warm_up()

    def publish(self, value: float) -> None:
        self.pub.publish(self._msg(data=float(value)))

    def warm_up(self) -> None:
        """Until one message got through (discovery is complete both ways)."""
        from ros_sugar.testing import wait_for

        def through() -> bool:
            self.publish(1e9)
            got = self.collect(timeout=0.5)
            return got is not None and len(got) > 0

        wait_for(through, WAIT, what=f"a message through raw {self.topic}")

    def collect(self, timeout: float = 5.0) -> dict[float, float] | None:
        """{seq: receive time} since the last collect; None if the listener did not answer in time."""
        from ros_sugar.testing import wait_for

        self._dumps += 1
        want = self._dumps
        self.publish(-float(want))
        marker = f"dump {want} "
        try:
            line = wait_for(lambda: next((ln for ln in _complete(self.proc.output()).splitlines()
                                          if ln.startswith(marker)), None), timeout, what="the raw listener's dump",
                            poll=0.005)
        except TimeoutError:
            return None
        return {float(k): float(v) for k, v in json.loads(line[len(marker):])}


def _complete(text: str) -> str:
    """`text` up to its last newline: a line still being written (a dump of 20,000 samples) is not read yet."""
    return text[:text.rfind("\n") + 1]
