"""The README's first recipe runs as written, and every relative link of the docs leads to a file.

The first ```python block of README.md is written to a file and run as a real process (multi-process
mode: the launcher, the Monitor and one component process); a message on its topic fires its event,
the component method's log line shows, SIGINT ends it all with exit 0 and no process left.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from rclpy.node import Node
from std_msgs.msg import Float32

from ros_sugar.testing import wait_for
from ros_sugar_monitor.processes import ProcessSupervisor
from ros_sugar_monitor.testing import interrupt_and_expect_a_clean_exit

ROOT = Path(__file__).resolve().parents[3]
README = ROOT / "README.md"
_FENCE = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def first_python_block(text: str) -> str:
    """The body of the first ```python fenced block of a Markdown text."""
    found = _FENCE.search(text)
    assert found is not None, "README.md has no ```python block"
    return found.group(1)


def relative_links(text: str) -> list[str]:
    """The targets of the Markdown links of `text` that name a file of the repository (no URL, no bare #anchor),
    without their #anchor."""
    targets = (m.group(1) for m in _LINK.finditer(text))
    return [t.split("#", 1)[0] for t in targets if not re.match(r"[a-z][a-z0-9+.-]*:", t) and not t.startswith("#")]


def test_relative_links_are_found_and_urls_and_anchors_skipped() -> None:
    text = "[a](docs/a.md) [b](b.md#part) [c](https://x.org/y) [d](#local) ![e](docs/e.png) [f](mailto:x@y)"
    assert relative_links(text) == ["docs/a.md", "b.md", "docs/e.png"]


def test_every_relative_link_of_the_readme_and_docs_points_to_a_file() -> None:
    pages = [README, *sorted((ROOT / "docs").glob("*.md"))]
    broken = [f"{page.relative_to(ROOT)}: {target}" for page in pages
              for target in relative_links(page.read_text(encoding="utf-8"))
              if not (page.parent / target).exists()]
    assert not broken, "links to files that do not exist:\n" + "\n".join(broken)


def test_the_readme_first_recipe_runs_as_written(tmp_path: Path, processes: ProcessSupervisor, probe: Node) -> None:
    """Imports to bringup(): up, a low battery message fires the event, the method runs in its process, SIGINT: 0."""
    source = first_python_block(README.read_text(encoding="utf-8"))
    assert "launcher.bringup()" in source and 'if __name__ == "__main__":' in source, source
    recipe = tmp_path / "first_recipe.py"
    recipe.write_text(source, encoding="utf-8")
    proc = processes.start([sys.executable, str(recipe)], name="first_recipe")
    wait_for(lambda: "launcher: up" in proc.output() or proc.poll() is not None, 60.0, what="the recipe up")
    assert proc.poll() is None, proc.output()
    publisher = probe.create_publisher(Float32, "/battery_level", 10)

    def published_and_acted() -> bool:  # published until seen: the Monitor finds the publisher in its own time
        publisher.publish(Float32(data=10.0))
        return "slowing down to 0.3 m/s" in proc.output() or proc.poll() is not None

    wait_for(published_and_acted, 30.0, poll=0.05, what="the event's action in the navigator's process")
    out = proc.output()
    assert proc.poll() is None, out
    assert "event 'low_battery' fired" in out and "battery low" in out, out
    interrupt_and_expect_a_clean_exit(proc, children=2)

