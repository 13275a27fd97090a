"""Sugar benchmarks (`make bench`): every figure is a ratio against a baseline measured in the same run.

One module per section, each with ``run() -> list[dict]`` (bench/_common.py says what a figure holds):

    conditions  condition evaluation vs a hand-written lambda
    dispatch    (b) per-message cost with 1 / 100 / 1,000 / 10,000 events, 1 of which reads the topic
    profile     where a firing's time goes (bench/profile_firing.py): CPU per firing per stage, and the levers
    latency     (a) publish -> action / component method, threaded and multi-process, vs raw rclpy across
                processes (+ a raw service call); (g) an event on every message at 2 kHz for 10 s
    throughput  (c) highest rate the Monitor sustains on one topic with 100 events, nothing dropped
    delivery    (f) messages delivered to the Monitor and to a component's inputs at 1 and 2 kHz
    bringup     (d) bring-up time and resident memory of 1, 5, 20 components, multi-process
    recovery    (e) kill -9 of a component -> ACTIVE again; hung step -> restarted
    crashloop   (e) CPU of the whole system while a component crashes on every start
    persistent_fault  (e) a fault no restart fixes -> the seed's [restart, shutdown] x3 -> give-up
    multihost   (issue 20) 2-host bring-up vs 1-host, partition detection, heal -> events resumed (root)
    replay      `sugar replay` (when bench/replay.py exists)

``python bench/run.py [section ...]`` runs the sections named (default: all), prints one table and
writes bench/results.json (with the machine it ran on). A target that is missed prints as MISSED;
the exit code is 0 unless a section could not run. ``python bench/run.py --markdown`` prints
bench/results.json as the README's table.
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import sys
import time
import traceback
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import BENCH_DIR, Figure, ros_environment

SECTIONS = ["conditions", "dispatch", "profile", "latency", "throughput", "delivery", "bringup", "recovery",
            "crashloop", "persistent_fault", "multihost"]
if (BENCH_DIR / "replay.py").exists():
    SECTIONS.append("replay")


_MODULES = {"profile": "profile_firing"}  # a section whose module has another name


def machine() -> dict[str, Any]:
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())
    return {"nproc": os.cpu_count(), "cpu": cpu, "python": platform.python_version(),
            "system": f"{platform.system()} {platform.release()}",
            "load_average": [round(x, 2) for x in os.getloadavg()]}


def _number(value: float, unit: str) -> str:
    if unit in ("ns", "Hz", "MiB") or abs(value) >= 100:
        return f"{value:,.0f}"
    return f"{value:.2f}" if abs(value) >= 1 else f"{value:.3f}"


def print_table(figures: list[Figure]) -> None:
    width = max(len(f["figure"]) for f in figures)
    section = None
    for f in figures:
        if f["section"] != section:
            section = f["section"]
            print(f"\n{section}")
            print(f"  {'figure':<{width}}  {'Sugar':>10}  {'baseline':>10}  {'unit':<4}  {'ratio':>7}  target")
        verdict = "" if not f["target"] else ("ok" if f["met"] else "MISSED")
        print(f"  {f['figure']:<{width}}  {_number(f['value'], f['unit']):>10}  {_number(f['baseline'], f['unit']):>10}"
              f"  {f['unit']:<4}  {f['ratio']:>6.2f}x  {f['target']} {verdict}".rstrip())


def markdown(results: dict[str, Any]) -> str:
    """bench/results.json as a Markdown table (the README's), with the machine it ran on."""
    m = results["machine"]
    lines = [f"Measured by `make bench` on {m['nproc']} cores ({m['cpu']}), Python {m['python']}, "
             f"{m['system']}, load average {', '.join(map(str, m['load_average']))} at the start "
             "(the machine is shared with other work).", "",
             "| section | figure | Sugar | baseline | ratio | target | |", "|---|---|---:|---:|---:|---|---|"]
    for f in results["figures"]:
        verdict = "" if not f["target"] else ("ok" if f["met"] else "**MISSED**")
        unit = f["unit"]
        lines.append(f"| {f['section']} | {f['figure'].strip().lstrip('.').strip()} | "
                     f"{_number(f['value'], unit)} {unit} | {_number(f['baseline'], unit)} {unit} | "
                     f"{f['ratio']:.2f}x | {f['target']} | {verdict} |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if argv == ["--markdown"]:
        print(markdown(json.loads((BENCH_DIR / "results.json").read_text())))
        return 0
    names = argv or SECTIONS
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        print(f"bench: unknown section(s) {', '.join(unknown)}; the sections are: {', '.join(SECTIONS)}",
              file=sys.stderr)
        return 2
    domain = ros_environment()
    about = machine()
    print(f"Sugar bench on {about['nproc']} x {about['cpu']}, Python {about['python']}, ROS_DOMAIN_ID {domain}, "
          f"load average {about['load_average']}")
    figures: list[Figure] = []
    errors = []
    began = time.monotonic()
    for name in names:
        t0 = time.monotonic()
        print(f"running {name} ...", flush=True)
        try:
            rows = importlib.import_module(_MODULES.get(name, name)).run()
        except Exception as exc:
            traceback.print_exc()
            errors.append(f"{name}: {type(exc).__name__}: {exc}")
            continue
        figures.extend(rows)
        print(f"  {name}: {len(rows)} figure(s) in {time.monotonic() - t0:.1f} s", flush=True)
    if figures:
        print_table(figures)
    judged = [f for f in figures if f["target"]]
    missed = [f for f in judged if not f["met"]]
    print(f"\n{len(judged) - len(missed)} of {len(judged)} targets met"
          + (f"; MISSED: {'; '.join(f['section'] + ': ' + f['figure'] for f in missed)}" if missed else "")
          + f" ({time.monotonic() - began:.0f} s)")
    for error in errors:
        print(f"ERROR (section not run): {error}", file=sys.stderr)
    out = BENCH_DIR / "results.json"
    if argv:  # a partial run updates the sections it ran
        try:
            previous = json.loads(out.read_text())["figures"]
        except (OSError, ValueError, KeyError):
            previous = []
        ran = {f["section"] for f in figures}
        figures = [f for f in previous if f["section"] not in ran] + figures
    out.write_text(json.dumps({"machine": about, "sections": names, "figures": figures}, indent=1) + "\n")
    print(f"written: {out}")
    return 1 if errors else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
