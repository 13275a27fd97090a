"""The demo's files: the timeline as JSON and a plot of the run (matplotlib, Agg backend: no display needed).

The plot has three panels over the same time axis (seconds since the demo started): the battery
level with the recipe's thresholds, the robot's x with the zone signal (1 while
``zone[0] <= x <= zone[1]``), both marked with the events that fired, the failures reported, the
Monitor's restarts, the recoveries, the give-ups and the respawns; and the recovery episodes of the
components' own fallbacks (``sugar/recoveries``), one lane per component: each attempt with its
action and how it was judged (verified, unverified, failed, succeeded), and how the episode ended.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ros_sugar.errors import SugarError

from .probe import Entry, Episode, Probe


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
          "restart": ("tab:brown", "-."), "respawn": ("tab:purple", "-."), "giveup": ("black", "-")}
# attempt outcome -> colour in the recoveries panel; action (method name) -> marker
_OUTCOMES = {"verified": "tab:green", "succeeded": "tab:blue", "unverified": "tab:orange", "failed": "tab:red",
             "raised": "tab:red", "timed_out": "tab:red", "cancelled": "tab:gray", "running": "tab:gray",
             "verifying": "tab:gray"}
_ACTIONS = {"restart": "o", "shutdown": "s", "reset_algorithm": "^"}
_SAME_SUCCESS = 0.3  # seconds: a HEALTHY this close before an attempt's "verifying" is that attempt's own


def marks(timeline: Sequence[Entry]) -> list[tuple[float, str, str]]:
    """(time, kind, label) of every firing, failure, recovery, give-up, Monitor restart and respawn on `timeline`.

    A recovery of a component's own fallbacks is judged by what follows it: from an attempt's "verifying"
    to its verdict, the component's status changes are no marks (nor is the HEALTHY its attempt's success
    set just before); its episode's end is: recovered (a recovery) or given up (a give-up)."""
    found: list[tuple[float, str, str]] = []
    failing: set[str] = set()
    verifying: set[str] = set()  # components with an own fallback attempt in its verification window
    for e in timeline:
        if e.kind == "event":
            found.append((e.t, "firing", str(e.fields["event"])))
        elif e.kind == "recovery" and e.fields.get("source") == "fallbacks":
            component = str(e.fields["component"])
            outcome, state = e.fields.get("outcome"), e.fields.get("state")
            if outcome == "verifying":
                verifying.add(component)
                if _drop_own_flap(found, component, e.t):
                    failing.add(component)
            elif outcome is not None:
                verifying.discard(component)
            elif state == "recovered":
                verifying.discard(component)
                if component in failing:
                    failing.discard(component)
                    found.append((e.t, "recovery", f"{component} recovered (verified)"))
            elif state == "gave_up":
                verifying.discard(component)
                found.append((e.t, "giveup", f"{component}: own fallbacks gave up"))
        elif e.kind == "status" and "level" in e.fields and "silence_s" not in e.fields:
            component, level = str(e.fields["component"]), str(e.fields["level"])
            if component in verifying:
                continue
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


def _drop_own_flap(found: list[tuple[float, str, str]], component: str, t: float) -> bool:
    """Drop the HEALTHY mark of `component` that its attempt's own success set just before `t` (its
    "verifying" arrives after the status: another topic), and its failure marks since; True if there was one."""
    healthy = next((i for i in range(len(found) - 1, -1, -1) if found[i][1] == "recovery"
                    and found[i][2] == f"{component} healthy" and t - found[i][0] <= _SAME_SUCCESS), None)
    if healthy is None:
        return False
    found[healthy:] = [m for m in found[healthy + 1:] if not (m[1] == "failure" and m[2].startswith(f"{component}: "))]
    return True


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
        "recoveries": [e.to_dict() for e in probe.episodes],
        "checks": [{"what": c.what, "expected": c.expected, "seen": seen, "ok": held} for c, held, seen in rows],
    }
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    return path


def write_plot(path: Path, probe: Probe, *, title: str, zone: tuple[float, float],
               thresholds: Sequence[float]) -> Path:
    """The battery level and the zone signal over time, with firings, failures, recoveries, give-ups and respawns
    marked, and the recovery episodes of the components' own fallbacks."""
    import matplotlib

    logging.getLogger("matplotlib").setLevel(logging.WARNING)  # not its font-cache notice, in the launcher's format
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    battery = probe.series.get("/battery_level", [])
    odom = probe.series.get("/odom", [])
    fig, (top, bottom, lanes) = plt.subplots(3, 1, sharex=True, figsize=(11, 8.5), height_ratios=[3, 2, 1.6])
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
    lanes.set_xlabel("seconds since the demo started")
    seen: set[str] = set()
    last, height = -1.0, 1.0
    for t, kind, label in marks(probe.timeline):
        height = 1.0 if t - last > 0.35 or height < 0.5 else height - 0.3  # labels of close marks one below the other
        last = t
        colour, style = _MARKS[kind]
        for ax in (top, bottom, lanes):
            ax.axvline(t, color=colour, linestyle=style, linewidth=1.0, alpha=0.35 if ax is lanes else 1.0,
                       label=kind if ax is top and kind not in seen else None)
        seen.add(kind)
        top.annotate(label, (t, height), xycoords=("data", "axes fraction"), rotation=90, fontsize=7,
                     va="top", ha="right", color=colour)
    top.legend(loc="lower left", fontsize=8)
    lines, labels = bottom.get_legend_handles_labels()
    more, more_labels = signal.get_legend_handles_labels()
    bottom.legend(lines + more, labels + more_labels, loc="upper left", fontsize=8)
    _plot_episodes(lanes, [e for e in probe.episodes if e.source == "fallbacks"])
    top.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _plot_episodes(ax: Any, episodes: Sequence[Episode]) -> None:
    """One lane per component: each episode a line from its start to its end, each attempt a marker
    (shape: the action, colour: its outcome) labelled with its action, and how the episode ended."""
    components = list(dict.fromkeys(e.component for e in episodes))
    ax.set_ylim(-0.6, max(len(components), 1) - 0.4 + 0.9)
    ax.set_yticks(range(len(components)), components, fontsize=8)
    ax.set_ylabel("own fallbacks", fontsize=9)
    shown: set[str] = set()
    for episode in episodes:
        y = components.index(episode.component)
        end = episode.t_closed if episode.t_closed is not None else max([a[2] for a in episode.attempts],
                                                                        default=episode.t0)
        ax.plot([episode.t0, end], [y, y], color="lightgray", linewidth=3, solid_capstyle="butt", zorder=1)
        for action, outcome, t, _ in episode.attempts:
            name = action.rsplit(".", 1)[-1]
            colour = _OUTCOMES.get(outcome, "tab:gray")
            ax.scatter([t], [y], marker=_ACTIONS.get(name, "D"), color=colour, s=36, zorder=3,
                       label=outcome if outcome not in shown else None)
            shown.add(outcome)
            ax.annotate(name, (t, y), xytext=(0, 7), textcoords="offset points", rotation=90, fontsize=6.5,
                        ha="center", va="bottom", color=colour)
        if episode.closed:
            verdict = episode.state.replace("_", " ")
            ax.annotate(verdict, (end, y), xytext=(4, -3), textcoords="offset points", fontsize=7.5, va="top",
                        color="black" if episode.state == "gave_up" else "tab:green")
    if shown:
        ax.legend(loc="upper left", fontsize=7, ncol=len(shown))
