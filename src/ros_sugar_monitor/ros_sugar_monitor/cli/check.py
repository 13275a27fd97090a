"""``sugar check TARGET [--json]``: the recipe's events, topics, options and actions, then its findings."""

from __future__ import annotations

import json
from typing import Any, TextIO

from ..recipe_hosts import LOCAL_HOST
from .findings import Finding, describe, findings
from .recipe_file import RecipeLoadError, load_recipe


def report(target: str) -> dict[str, Any]:
    """The check of `target` as JSON-ready data (a load error is one ``refused`` finding)."""
    try:
        loaded = load_recipe(target)
    except RecipeLoadError as exc:
        found = [Finding("error", "refused", str(exc))]
        return {"recipe": target, "loaded": False, "components": [], "events": [],
                "findings": [f.to_dict() for f in found], "errors": 1, "warnings": 0}
    found = findings(loaded.launcher.recipe)
    return {"recipe": target, "loaded": True, "launcher": loaded.where, **describe(loaded.launcher.recipe),
            "findings": [f.to_dict() for f in found],
            "errors": sum(f.level == "error" for f in found), "warnings": sum(f.level == "warning" for f in found)}


def _text(data: dict[str, Any], out: TextIO) -> None:
    if data["loaded"]:
        comps = data["components"]
        print(f"recipe {data['recipe']} ({data['launcher']}): {len(comps)} component(s), {data['mode']}, "
              f"{len(data['events'])} event(s)", file=out)
        hosts = data.get("hosts", {})
        if len(hosts) > 1 or LOCAL_HOST not in hosts:
            for host, names in hosts.items():
                print(f"  host {host}: {', '.join(names)}", file=out)
        for c in comps:
            outputs = ", ".join(c["outputs"]) or "-"
            where = "" if c.get("host", LOCAL_HOST) == LOCAL_HOST else f" on host {c['host']}"
            print(f"  component {c['name']} ({c['class']}){where}; outputs: {outputs}", file=out)
        for e in data["events"]:
            print(f"  event '{e['name']}': {e['condition']}", file=out)
            print(f"    topics: {_topics(e['topics'])}", file=out)
            if e["action_topics"]:
                print(f"    read by its actions (subscribed too): {_topics(e['action_topics'])}", file=out)
            if e["options"]:
                print("    options: " + ", ".join(k if v is True else f"{k}={v:g}" for k, v in e["options"].items()),
                      file=out)
            for i, a in enumerate(e["actions"], 1):
                print(f"    action {i}: {a}", file=out)
    print("findings:" if data["findings"] else "findings: none", file=out)
    for f in data["findings"]:
        print("  " + str(Finding(f["level"], f["code"], f["reason"], f["event"])), file=out)
    print(f"{data['errors']} error(s), {data['warnings']} warning(s)", file=out)


def run(target: str, *, as_json: bool, out: TextIO) -> int:
    data = report(target)
    if as_json:
        json.dump(data, out, indent=2)
        out.write("\n")
    else:
        _text(data, out)
    return 1 if data["errors"] else 0


def _topics(topics: list[dict[str, Any]]) -> str:
    return ", ".join(f"{t['name']} ({t['type']}, data_timeout "
                     f"{'none' if t['data_timeout'] is None else format(t['data_timeout'], 'g') + ' s'})"
                     for t in topics)
