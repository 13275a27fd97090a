"""The ``sugar`` command: ``check`` a recipe, ``replay`` a recording through it, watch ``status`` and ``events``,
run a ``host`` agent.

``main(argv)`` parses the arguments and hands over; the work is in `check`, `replay`, `live`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ros_sugar.errors import InvalidConfig, SugarError

__all__ = ["main"]

_TARGET_HELP = """\
TARGET is a recipe file (recipe.py) or module (my_pkg.recipe), optionally :NAME. The recipe is
imported as a module (never run as __main__, so a bringup() guarded under
`if __name__ == "__main__":` does not run), and its Launcher is taken from, in order: :NAME (a
Launcher, or a function taking no arguments that returns one or a tuple holding one); the one
Launcher the module holds at module level; a function recipe() or build() taking no arguments.
A recipe that calls bringup() at import is refused before it is imported."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sugar", description="Check, replay and watch Sugar recipes.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{check,replay,status,events,web,host}")
    check = sub.add_parser(
        "check", help="check a recipe without starting anything", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Print each event of the recipe with its topics, options and actions, then the findings: "
                    "errors (exit 1) for what bringup would refuse and conditions that can never be true; "
                    "warnings for conditions true on every message, self-triggering actions, opposite lifecycle "
                    "actions, topics no component publishes, hold_for/keep_event_delay beyond data_timeout, "
                    "and ANDs that are rarely knowable.\n\n" + _TARGET_HELP)
    check.add_argument("target", metavar="TARGET")
    check.add_argument("--json", action="store_true", help="machine-readable output")
    replay = sub.add_parser(
        "replay", help="run a recipe's events over an MCAP recording",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Feed the recording's messages on the recipe's topics, in log-time order, through the "
                    "Monitor's EventDispatcher on a simulated clock; print what would have fired, when, on which "
                    "values, and which actions would have run; write the timeline as JSON and a PNG plot.\n\n"
                    + _TARGET_HELP)
    replay.add_argument("target", metavar="TARGET")
    replay.add_argument("recording", help="an MCAP file (ROS 2, CDR): what rosbag2 or Launcher(record=...) writes; "
                                          "RECORDING.mcap reads its segments RECORDING.1.mcap, ... too, in order")
    replay.add_argument("--json", dest="json_out", metavar="FILE",
                        help="timeline JSON file (default: RECORDING with .timeline.json)")
    replay.add_argument("--png", metavar="FILE", help="plot file (default: RECORDING with .timeline.png)")
    replay.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    replay.add_argument("--execute", action="store_true",
                        help="run the recipe's plain functions (never built-ins or component methods)")
    replay.add_argument("--quiet", action="store_true", help="print the summary only, not each firing")
    status = sub.add_parser("status", help="a live table of every component (Ctrl-C to quit)")
    status.add_argument("--interval", type=float, default=1.0, help="seconds between refreshes (default 1)")
    events = sub.add_parser("events", help="a live tail of /sugar/events (Ctrl-C to quit)")
    host = sub.add_parser("host", help="run this host's agent: it starts the components of recipes' "
                                       "add_pkg(host=NAME) here (docs/multihost.md)")
    host.add_argument("--name", required=True, help="this host's name, as recipes give it: add_pkg(host=NAME)")
    web = sub.add_parser(
        "web", help="a live page of the running system in a browser (Ctrl-C to quit)",
        description="Serve a page of every component (lifecycle, health, heartbeat, restarts, recovery), a live "
                    "timeline (firings, failures, recoveries, respawns, values) and every event with why it is not "
                    "firing now (docs/web.md). Read-only unless --allow-actions. With --replay RECORDING TARGET: "
                    "the timeline of a recording replayed through a recipe's events, stepped through.")
    web.add_argument("--port", type=int, default=8321, help="TCP port (default 8321; 0: any free one)")
    web.add_argument("--host", default="127.0.0.1",
                     help="address to bind (default 127.0.0.1: this machine only; another one only when asked)")
    web.add_argument("--allow-actions", action="store_true",
                     help="show the buttons that act (lifecycle restart, execute_method); without it the page only "
                          "reads")
    web.add_argument("--replay", nargs=2, metavar=("RECORDING", "TARGET"),
                     help="an MCAP recording and the recipe (TARGET, as for sugar replay) to replay it through")
    for live in (status, events, web):
        live.add_argument("--namespace", default="", type=_namespace_arg, metavar="NS",
                          help="the recipe of Launcher(namespace=NS): its components, /NS/sugar/events")
    return parser


def _namespace_arg(value: str) -> str:
    """A ``--namespace`` value: a ROS namespace (``robot1``, ``/fleet/robot1``), without its outer slashes."""
    from ros_sugar.io.names import topic_name_error

    name = value.strip("/")
    problem = topic_name_error("/" + name) if name else None
    if problem is not None:
        raise argparse.ArgumentTypeError(f"{value!r} is not a ROS namespace: {problem}")
    return name


def _replay(args: argparse.Namespace) -> int:
    from .recipe_file import load_recipe
    from .replay import Replay, TimelineEntry, TimelineFile, entry_line, replay, write_png

    loaded = load_recipe(args.target)
    pairs = loaded.launcher.events_actions
    recording = Path(args.recording)
    json_path = Path(args.json_out) if args.json_out else recording.with_suffix(".timeline.json")
    print(f"sugar replay: {len(pairs)} event(s) of {args.target} over {recording}")
    timeline = TimelineFile(json_path)
    result: Replay | None = None

    def on_firing(entry: TimelineEntry) -> None:
        timeline.add(entry)
        if not args.quiet:
            print(entry_line(entry), flush=True)

    try:
        result = replay(pairs, recording, execute=args.execute, on_firing=on_firing)
    finally:
        timeline.close(result)
    assert result is not None
    for name in result.polled:
        print(f"  note: event '{name}' is polled from a function, not a condition on topic data: not replayed")
    for topic in result.missing_topics:
        readers = [e.name for e, _ in pairs if topic in e.topics]
        print(f"  note: the recording has no '{topic}': event(s) {', '.join(repr(r) for r in readers)} "
              "see no data there (unknown, never true)")
    firings = len(result.timeline) + result.dropped_firings
    span = (result.end_ns - result.start_ns) / 1e9 if result.start_ns is not None and result.end_ns else 0.0
    print(f"sugar replay: {firings} firing(s) over {span:.3f} s of recording; {result.messages} message(s) replayed "
          f"in {result.seconds:.3f} s ({result.rate:,.0f} msg/s)")
    if len(result.segments) > 1 or not all(s.complete for s in result.segments):
        for segment in result.segments:
            print(f"  segment {segment.note()}")
    print(f"  timeline: {json_path}")
    if not args.no_plot:
        png_path = Path(args.png) if args.png else recording.with_suffix(".timeline.png")
        write_png(result, png_path)
        print(f"  plot: {png_path}")
    return 0


def _web(args: argparse.Namespace, ros_args: list[str]) -> int:
    from ..web.run import run_live, run_replay

    if not 0 <= args.port <= 65535:
        raise InvalidConfig(f"--port: {args.port} is not a TCP port (0..65535)")
    if args.replay:
        if args.allow_actions:
            raise InvalidConfig("--allow-actions: a replay has nothing to act on")
        recording, target = args.replay
        return run_replay(args.host, args.port, target, recording)
    return run_live(args.host, args.port, args.namespace, args.allow_actions, ros_args)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    args = _parser().parse_args(argv)
    try:
        if args.command == "check":
            from .check import run

            return run(args.target, as_json=args.json, out=sys.stdout)
        if args.command == "replay":
            return _replay(args)
        if args.command == "host":
            from ..host_agent import main as run_host

            return run_host(args.name, ros_args)
        if args.command == "web":
            return _web(args, ros_args)
        from .live import run_events, run_status

        if args.command == "status":
            return run_status(args.interval, ros_args, args.namespace)
        return run_events(ros_args, args.namespace)
    except SugarError as exc:
        print(f"sugar {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
