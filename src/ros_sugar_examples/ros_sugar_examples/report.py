"""The demo's files: the timeline as JSON and a plot of the run (matplotlib, Agg backend: no display needed).

The plot has two panels over the same time axis (seconds since the demo started): the battery
level with the recipe's thresholds, and the robot's x with the zone signal (1 while
``zone[0] <= x <= zone[1]``); both are marked with the events that fired, the failures reported,
the Monitor's restarts, the recoveries and the respawns.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ros_sugar.errors import SugarError

from .probe import Entry, Probe


class InvalidOutput(SugarError, ValueError):
    """The directory asked for the demo's files cannot be one."""


def output_dir(text: str) -> Path:
    """`text` as the directory for the demo's files (made if missing); InvalidOutput if it cannot be one."""
    path = Path(text)
    existing = next((p for p in (path, *path.parents) if p.exists()), None)
    if existing is not None and not existing.is_dir():
        raise InvalidOutput(f"--output {text!r}: {str(existing)!r} is a file; expected a directory (or a new path)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidOutput(f"--output {text!r}: cannot make the directory: {exc.strerror}") from exc
    return path

# kind of mark -> (colour, line style)
_MARKS = {"firing": ("tab:blue", "-"), "failure": ("tab:red", ":"), "recovery": ("tab:green", "--"),
          "restart": ("tab:brown", "-."), "respawn": ("tab:purple", "-.")}


def marks(timeline: Sequence[Entry]) -> list[tuple[float, str, str]]:
    """(time, kind, label) of every firing, failure, recovery, Monitor restart and respawn on `timeline`."""
    found: list[tuple[float, str, str]] = []
    failing: set[str] = set()
    for e in timeline:
        if e.kind == "event":
            found.append((e.t, "firing", str(e.fields["event"])))
        elif e.kind == "status" and "level" in e.fields and "silence_s" not in e.fields:
            component, level = str(e.fields["component"]), str(e.fields["level"])
            if level != "HEALTHY":
                failing.add(component)
                found.append((e.t, "failure", f"{component}: {level.lower()}"))
            elif component in failing:
                failing.discard(component)
                found.append((e.t, "recovery", f"{component} healthy"))
        elif e.kind == "launcher" and "exited with" in e.text:
            crashed = e.text.split("launcher: component ", 1)[-1].split(":")[0]  # "'name' exited with 3"
            failing.add(crashed.split("'")[1])
            found.append((e.t, "failure", crashed))
        elif e.kind == "launcher" and "' active (pid" in e.text:
            component = e.text.split("'")[1]
            if component in failing:
                failing.discard(component)
                found.append((e.t, "recovery", f"{component} active again"))
        elif e.kind == "launcher" and "respawned" in e.text:
            found.append((e.t, "respawn", e.text.split("launcher: ", 1)[-1]))
        elif e.fields.get("logger") == "monitor" and "lifecycle restart" in e.text and "succeeded" not in e.text:
            found.append((e.t, "restart", "Monitor: lifecycle restart"))
    return found


def write_json(path: Path, probe: Probe, rows: Sequence[tuple[Any, bool, str]], *, mode: str, started: float,
               ok: bool) -> Path:
    """The run as one JSON document: the timeline, the marks, the data series and the checks."""
    path.parent.mkdir(parents=True, exist_ok=True)
    document = {
        "mode": mode,
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "ok": ok,
        "timeline": [{"t": round(e.t, 4), "kind": e.kind, "text": e.text, **e.fields} for e in probe.timeline],
        "marks": [{"t": round(t, 4), "kind": kind, "label": label} for t, kind, label in marks(probe.timeline)],
        "series": {topic: [[round(t, 4), v] for t, v in values] for topic, values in probe.series.items()},
        "checks": [{"what": c.what, "expected": c.expected, "seen": seen, "ok": held} for c, held, seen in rows],
    }
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    return path


def write_plot(path: Path, probe: Probe, *, title: str, zone: tuple[float, float],
               thresholds: Sequence[float]) -> Path:
    """The battery level and the zone signal over time, with firings, failures, recoveries and respawns marked."""
    import matplotlib

    logging.getLogger("matplotlib").setLevel(logging.WARNING)  # not its font-cache notice, in the launcher's format
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    battery = probe.series.get("/battery_level", [])
    odom = probe.series.get("/odom", [])
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(11, 6.5), height_ratios=[3, 2])
    top.plot([t for t, _ in battery], [v for _, v in battery], color="tab:orange", label="battery level")
    for level in thresholds:
        top.axhline(level, color="grey", linewidth=0.8, linestyle="--")
        top.annotate(f"{level:g}", (0, level), xycoords=("axes fraction", "data"), fontsize=8, color="grey",
                     xytext=(2, 2), textcoords="offset points")
    top.set_ylabel("battery level")
    bottom.plot([t for t, _ in odom], [x for _, x in odom], color="tab:gray", label="robot x (m)")
    bottom.set_ylabel("x (m)")
    signal = bottom.twinx()
    signal.step([t for t, _ in odom], [1.0 if zone[0] <= x <= zone[1] else 0.0 for _, x in odom], where="post",
                color="tab:cyan", label="zone signal")
    signal.set_ylim(-0.1, 1.6)
    signal.set_yticks([0, 1])
    signal.set_ylabel("in zone")
    bottom.set_xlabel("seconds since the demo started")
    seen: set[str] = set()
    last, height = -1.0, 1.0
    for t, kind, label in marks(probe.timeline):
        height = 1.0 if t - last > 0.35 or height < 0.5 else height - 0.3  # labels of close marks one below the other
        last = t
        colour, style = _MARKS[kind]
        for ax in (top, bottom):
            ax.axvline(t, color=colour, linestyle=style, linewidth=1.0,
                       label=kind if ax is top and kind not in seen else None)
        seen.add(kind)
        top.annotate(label, (t, height), xycoords=("data", "axes fraction"), rotation=90, fontsize=7,
                     va="top", ha="right", color=colour)
    top.legend(loc="lower left", fontsize=8)
    lines, labels = bottom.get_legend_handles_labels()
    more, more_labels = signal.get_legend_handles_labels()
    bottom.legend(lines + more, labels + more_labels, loc="upper left", fontsize=8)
    top.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
