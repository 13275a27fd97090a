"""Bench section "replay": `sugar replay`'s throughput against just reading the same MCAP file, and its memory.

- Throughput: a recording of small messages (``std_msgs/Float32`` on the topic an event reads, every
  fourth message on a topic no event reads), replayed through a recipe of three events; the baseline
  is iterating the file's messages in log-time order with the same reader, decoding nothing. A second
  row compares that reader with the `mcap` package's own ordered iteration.
- Memory: the replay's peak of Python allocations (tracemalloc) on a recording 4x longer, as a ratio
  to the shorter one's: a streaming replay stays near 1. And a 1 GB recording (100,000 incompressible
  10 kB messages on a topic no event reads, 100,000 small ones on the event's topic) replayed in a
  process of its own: its peak RSS against that process's RSS before the replay.

``run()`` returns the rows `bench/run.py` prints; ``python bench/replay.py`` prints them alone.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

MESSAGES = 200_000
TARGET_RATE = 200_000.0  # msg/s
T0 = 1_700_000_000 * 10**9


def _write(path: Path, count: int) -> None:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float32, String

    from ros_sugar_monitor.recording import McapSink

    sink = McapSink(path)
    level = sink.channel("/bench/level", Float32)
    other = sink.channel("/bench/unrelated", String)
    data = [serialize_message(Float32(data=float(v))) for v in range(20)]
    text = serialize_message(String(data="x"))
    for i in range(count):
        if i % 4 == 3:
            sink.write(other, text, T0 + i * 1_000_000)
        else:
            sink.write(level, data[i % 20], T0 + i * 1_000_000)
    sink.finish()


def _recipe() -> list[tuple[Any, list[Any]]]:
    from ros_sugar import actions
    from ros_sugar.core import Event
    from ros_sugar.io import Topic

    level = Topic(name="/bench/level", msg_type="std_msgs/msg/Float32")
    log = actions.log(msg="x")
    return [(Event(level.msg.data < 5.0, on_change=True, name="low"), [log]),
            (Event(level.msg.data > 15.0, hold_for=0.01, name="high"), [log]),
            (Event((level.msg.data > 8.0) & (level.msg.data < 9.0), keep_event_delay=0.5, name="band"), [log])]


def _read_only(path: Path) -> tuple[int, float]:
    """Every message of the file in log-time order, with the reader replay uses, decoding nothing."""
    from mcap.reader import make_reader

    from ros_sugar_monitor.cli.mcap_chunks import iter_chunk_messages

    began = time.perf_counter()
    n = 0
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        for _ in iter_chunk_messages(f, summary, list(summary.channels)):
            n += 1
    return n, time.perf_counter() - began


def _library_read(path: Path) -> float:
    """Seconds the `mcap` package's own log-time-ordered iteration takes over the file."""
    from mcap.reader import make_reader

    began = time.perf_counter()
    with open(path, "rb") as f:
        for _ in make_reader(f).iter_messages(log_time_order=True):
            pass
    return time.perf_counter() - began


def _peak(path: Path) -> int:
    from ros_sugar_monitor.cli.replay import replay

    tracemalloc.start()
    try:
        replay(_recipe(), path)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _write_gigabyte(path: Path) -> None:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float32, UInt8MultiArray

    from ros_sugar_monitor.recording import McapSink

    sink = McapSink(path)
    big = sink.channel("/bench/camera", UInt8MultiArray)
    small = sink.channel("/bench/level", Float32)
    blobs = [serialize_message(UInt8MultiArray(data=os.urandom(10_000))) for _ in range(1000)]
    values = [serialize_message(Float32(data=float(v))) for v in range(20)]
    for i in range(100_000):
        sink.write(big, blobs[i % 1000], T0 + i * 1_000_000)
        sink.write(small, values[i % 20], T0 + i * 1_000_000 + 500_000)
    sink.finish()


_RSS_CHILD = """
import sys
sys.path.insert(0, sys.argv[2])
from replay import _recipe
from ros_sugar_monitor.cli.replay import replay

def peak_kb():  # VmHWM: this process image's peak RSS (ru_maxrss would count the parent's at fork)
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))

before = peak_kb()
replay(_recipe(), sys.argv[1])
print(before, peak_kb())
"""


def _gigabyte_rss(tmp: str) -> tuple[float, float, float]:
    """(file size GB, peak RSS MB before the replay, peak RSS MB after) of a 1 GB recording's replay."""
    path = Path(tmp) / "gigabyte.mcap"
    _write_gigabyte(path)
    out = subprocess.run([sys.executable, "-c", _RSS_CHILD, str(path), str(Path(__file__).parent)],
                         capture_output=True, text=True, check=True, timeout=600)
    before, after = (int(v) / 1e3 for v in out.stdout.split()[-2:])
    size = path.stat().st_size / 1e9
    path.unlink()
    return size, before, after


def run() -> list[dict[str, Any]]:
    from ros_sugar_monitor.cli.replay import replay

    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="sugar-bench-replay-") as tmp:
        path = Path(tmp) / "bench.mcap"
        _write(path, MESSAGES)
        read, read_s = _read_only(path)
        result = replay(_recipe(), path)
        fed = result.messages
        rate = read / result.seconds  # every message of the file passes the reader; `fed` of them are dispatched
        base = read / read_s
        firings = len(result.timeline) + result.dropped_firings
        rows.append({"section": "replay", "figure": f"replay: file messages/s ({read} small messages, {fed} "
                     f"dispatched, {firings} firings)", "value": rate, "baseline": base, "unit": "msg/s",
                     "ratio": rate / base, "target": f">= {TARGET_RATE:,.0f} msg/s", "met": rate >= TARGET_RATE})
        library = read / _library_read(path)
        rows.append({"section": "replay", "figure": "replay's MCAP reader vs the mcap package's, ordered, msg/s",
                     "value": base, "baseline": library, "unit": "msg/s", "ratio": base / library,
                     "target": ">= 1x", "met": base >= library})
        short = Path(tmp) / "short.mcap"
        _write(short, MESSAGES // 4)
        small, large = _peak(short), _peak(path)
        rows.append({"section": "replay", "figure": f"replay: peak memory, {MESSAGES // 1000}k vs "
                     f"{MESSAGES // 4000}k messages (tracemalloc)",
                     "value": large / 1e6, "baseline": small / 1e6, "unit": "MB", "ratio": large / small,
                     "target": "<= 1.5x (streams)", "met": large / small <= 1.5})
        size, before, after = _gigabyte_rss(tmp)
        rows.append({"section": "replay", "figure": f"replay: peak RSS of a {size:.2f} GB recording vs before it",
                     "value": after, "baseline": before, "unit": "MB", "ratio": after / before,
                     "target": "<= +100 MB", "met": after - before <= 100})
    return rows


if __name__ == "__main__":
    for row in run():
        print(f"{row['figure']:<78} {row['value']:>12,.1f} {row['unit']:<6} baseline {row['baseline']:>12,.1f}  "
              f"{row['ratio']:5.2f}x  target {row['target']}  {'met' if row['met'] else 'NOT met'}")
