"""`sugar check`: each finding on a recipe that has it and on one that does not; loading recipes; the command."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.condition import Condition
from ros_sugar.core.operators import OPERATORS, Operator, RefShape
from ros_sugar.io import Topic
from ros_sugar.io.fields import Kind
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.cli.check import report
from ros_sugar_monitor.cli.findings import Finding, findings
from ros_sugar_monitor.cli.recipe_file import RecipeLoadError, load_recipe
from ros_sugar_monitor.processes import resolve_executable

LEVEL = Topic(name="/level", msg_type="std_msgs/msg/Float32")
OTHER = Topic(name="/other", msg_type="std_msgs/msg/Float32")


def note(value: float = 0.0) -> bool:
    return True


def _launcher(events_actions: dict[Event, object], *, outputs: list[Topic] | None = None,
              multiprocessing: bool = True, components: list[BaseComponent] | None = None) -> Launcher:
    launcher = Launcher()
    nav = BaseComponent("nav", outputs=outputs if outputs is not None else [LEVEL, OTHER])
    launcher.add_pkg(components=components or [nav], events_actions=events_actions,
                     multiprocessing=multiprocessing)
    return launcher


def _codes(launcher: Launcher, code: str) -> list[Finding]:
    return [f for f in findings(launcher.recipe) if f.code == code]


def test_refusals_come_from_bringup_s_own_check() -> None:
    """What Launcher.start() would refuse (a lambda across processes) is an error naming the event; fixed, it is not."""
    event = Event(LEVEL.msg.data < 5.0, name="low")
    found = _codes(_launcher({event: Action(lambda: True)}), "refused")
    assert len(found) == 1 and found[0].level == "error" and found[0].event == "low"
    assert "cannot cross a process boundary" in found[0].reason
    assert _codes(_launcher({event: Action(note)}), "refused") == []
    assert _codes(_launcher({event: Action(lambda: True)}, multiprocessing=False), "refused") == []  # threaded: fine


def test_a_method_of_a_component_not_added_is_refused() -> None:
    """A component method of a component that is not in the recipe: refused, as bringup does."""
    stranger = BaseComponent("stranger")
    found = _codes(_launcher({Event(LEVEL.msg.data < 5.0, name="low"): Action(stranger.start)}), "refused")
    assert len(found) == 1 and "'stranger', which is not added to the launcher" in found[0].reason


def test_never_true_and_always_true() -> None:
    """An impossible condition is an error, a tautology a warning; an OnAny event and a plain one are neither."""
    never = Event((LEVEL.msg.data < 5.0) & (LEVEL.msg.data > 10.0), name="never")
    same = Event((LEVEL.msg.data == 3) & (LEVEL.msg.data != 3), name="same")
    always = Event((LEVEL.msg.data < 5.0) | (LEVEL.msg.data >= 5.0), name="always")
    fine = Event(LEVEL.msg.data < 5.0, name="fine")
    any_msg = Event(OTHER, name="any")
    launcher = _launcher({never: Action(note), same: Action(note), always: Action(note), fine: Action(note),
                          any_msg: Action(note)})
    assert {(f.event, f.level) for f in _codes(launcher, "never-true")} == {("never", "error"), ("same", "error")}
    assert [(f.event, f.level) for f in _codes(launcher, "always-true")] == [("always", "warning")]


def test_an_operator_without_interval_semantics_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    """An operator added to the table without Semantics: each event using it gets a finding naming the operator
    (its leaves are free booleans to the checker, which still finds what holds for any value of them)."""
    monkeypatch.setitem(OPERATORS, "near", Operator("near", "near", frozenset({Kind.FLOAT}), RefShape.VALUE,
                                                    lambda v, r: abs(v - r) < 0.5))
    near = Condition.leaf(LEVEL, ("data",), "near", 3.0)
    odd = Event(near, name="odd")
    never = Event(near & (LEVEL.msg.data < 1.0) & (LEVEL.msg.data > 2.0), name="odd_never")
    plain = Event(LEVEL.msg.data < 5.0, name="plain")
    launcher = _launcher({odd: Action(note), never: Action(note), plain: Action(note)})
    found = _codes(launcher, "unreasoned-operator")
    assert [(f.event, f.level) for f in found] == [("odd", "warning"), ("odd_never", "warning")]
    assert all("operator 'near' has no interval semantics" in f.reason for f in found)
    assert [f.event for f in _codes(launcher, "never-true")] == ["odd_never"]
    assert _codes(launcher, "always-true") == []


def test_self_trigger() -> None:
    """publish_message on the event's own topic, or a method of a component that outputs it: a possible loop."""
    loop = Event(LEVEL.msg.data < 5.0, name="loop")
    from std_msgs.msg import Float32

    found = _codes(_launcher({loop: actions.publish_message(topic=LEVEL, msg=Float32(data=9.0))}), "self-trigger")
    assert len(found) == 1 and "publishes on '/level'" in found[0].reason
    nav = BaseComponent("nav", outputs=[LEVEL])
    found = _codes(_launcher({loop: Action(nav.start)}, components=[nav]), "self-trigger")
    assert len(found) == 1 and "declares '/level'" in found[0].reason
    assert _codes(_launcher({loop: actions.publish_message(topic=OTHER, msg=Float32(data=9.0))}), "self-trigger") == []
    quiet = BaseComponent("nav", outputs=[OTHER])
    assert _codes(_launcher({loop: Action(quiet.start)}, components=[quiet]), "self-trigger") == []


def test_opposite_lifecycle_actions() -> None:
    """stop vs start of one component from events TRUE on the same data: a warning; on disjoint data: none."""
    nav = BaseComponent("nav", outputs=[LEVEL, OTHER])
    low = Event(LEVEL.msg.data < 5.0, name="low")
    lower = Event(LEVEL.msg.data < 3.0, name="lower")
    high = Event(LEVEL.msg.data > 10.0, name="high")
    found = _codes(_launcher({low: actions.stop(component=nav), lower: actions.start(component=nav)},
                             components=[nav]), "opposite-lifecycle")
    assert len(found) == 1 and found[0].event == "low" and "'lower'" in found[0].reason
    assert _codes(_launcher({low: actions.stop(component=nav), high: actions.start(component=nav)},
                            components=[nav]), "opposite-lifecycle") == []
    assert _codes(_launcher({low: actions.stop(component=nav), lower: actions.stop(component=nav)},
                            components=[nav]), "opposite-lifecycle") == []


def test_topics_no_component_publishes_are_listed_once() -> None:
    """Topics read by events that no component outputs: one warning naming each; none when all are outputs."""
    a, b = Event(LEVEL.msg.data < 5.0, name="a"), Event(OTHER.msg.data < 5.0, name="b")
    found = _codes(_launcher({a: Action(note), b: Action(note)}, outputs=[]), "no-publisher")
    assert len(found) == 1 and "'/level' (read by 'a')" in found[0].reason and "'/other'" in found[0].reason
    assert "sensors" in found[0].reason
    assert _codes(_launcher({a: Action(note), b: Action(note)}), "no-publisher") == []


def test_hold_and_delay_beyond_the_data_timeout() -> None:
    """hold_for / keep_event_delay above the topic's data_timeout (1 s): a warning each; below it: none."""
    held = Event(LEVEL.msg.data < 5.0, hold_for=2.0, name="held")
    delayed = Event(LEVEL.msg.data < 5.0, keep_event_delay=3.0, name="delayed")
    short = Event(LEVEL.msg.data < 5.0, hold_for=0.5, keep_event_delay=0.5, name="short")
    never_stale = Topic(name="/calm", msg_type="std_msgs/msg/Float32", data_timeout=None)
    calm = Event(never_stale.msg.data < 5.0, hold_for=9.0, name="calm")
    found = _codes(_launcher({held: Action(note), delayed: Action(note), short: Action(note), calm: Action(note)}),
                   "hold-vs-timeout")
    assert sorted((f.event, f.reason.split()[0]) for f in found) == [("delayed", "keep_event_delay"),
                                                                      ("held", "hold_for")]


def test_an_and_across_short_timeouts_is_rarely_knowable() -> None:
    """An AND needing /fast (0.1 s) and /level (1 s) fresh at once: a warning; with a never-stale topic: none."""
    fast = Topic(name="/fast", msg_type="std_msgs/msg/Float32", data_timeout=0.1)
    calm = Topic(name="/calm", msg_type="std_msgs/msg/Float32", data_timeout=None)
    both = Event((fast.msg.data < 1.0) & (LEVEL.msg.data < 5.0), name="both")
    found = _codes(_launcher({both: Action(note)}), "rarely-knowable")
    assert len(found) == 1 and "'/fast' must publish at least every 0.1 s" in found[0].reason
    assert _codes(_launcher({Event((fast.msg.data < 1.0) & (calm.msg.data < 5.0)): Action(note)}),
                  "rarely-knowable") == []
    assert _codes(_launcher({Event((fast.msg.data < 1.0) | (LEVEL.msg.data < 5.0)): Action(note)}),
                  "rarely-knowable") == []


# --- recipe files ------------------------------------------------------------------------------------
RECIPE = """\
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar_monitor import Launcher

level = Topic(name="/level", msg_type="std_msgs/msg/Float32")


class Local(BaseComponent):
    pass


def alarm(value: float) -> bool:
    return True


def recipe():
    launcher = Launcher()
    launcher.add_pkg(components=[Local("local", outputs=[level])], multiprocessing=True,
                     events_actions={{Event({condition}, name="low"): Action(alarm)}})
    return launcher


if __name__ == "__main__":
    recipe().bringup()
"""


def _recipe(tmp_path: Path, condition: str = "level.msg.data < 5.0", name: str = "my_recipe") -> Path:
    path = tmp_path / f"{name}.py"
    path.write_text(RECIPE.format(condition=condition))
    return path


def test_a_recipe_file_is_loaded_without_starting_anything(tmp_path: Path) -> None:
    """recipe() is found and called; the class and function defined in the file pass bringup's checks."""
    data = report(str(_recipe(tmp_path)))
    assert data["loaded"] and data["launcher"] == "recipe()" and data["errors"] == 0, data
    assert data["events"][0]["name"] == "low"
    assert data["events"][0]["actions"] == ["my_recipe:alarm (function, runs in the Monitor)"]
    assert data["components"][0]["class"] == "my_recipe:Local"


def test_a_condition_refused_at_construction_names_the_line(tmp_path: Path) -> None:
    """is_in([]) cannot even be built: the load error names the recipe's line and the reason."""
    data = report(str(_recipe(tmp_path, "level.msg.data.is_in([])", name="empty_choice")))
    assert data["errors"] == 1 and not data["loaded"]
    reason = data["findings"][0]["reason"]
    assert "empty_choice.py:20" in reason and "the list of reference values is empty" in reason


def test_an_unguarded_bringup_is_refused_before_import(tmp_path: Path) -> None:
    """A recipe that brings the system up at import is refused, and none of it runs (no marker written)."""
    marker = tmp_path / "ran"
    path = tmp_path / "eager.py"
    path.write_text(f"open({str(marker)!r}, 'w').close()\n" + RECIPE.format(condition="level.msg.data < 5.0")
                    .replace('if __name__ == "__main__":\n    recipe().bringup()', "recipe().bringup()"))
    with pytest.raises(RecipeLoadError, match=r"line 2\d brings the system up when the file is imported"):
        load_recipe(str(path))
    assert not marker.exists()


def test_no_launcher_found_says_the_convention(tmp_path: Path) -> None:
    """A module without a Launcher: the error says where sugar looks."""
    path = tmp_path / "empty_module.py"
    path.write_text("x = 1\n")
    with pytest.raises(RecipeLoadError, match="no Launcher found; sugar looks for a module-level Launcher"):
        load_recipe(str(path))
    with pytest.raises(RecipeLoadError, match="has no attribute 'nope'"):
        load_recipe(f"{path}:nope")


def test_the_command_prints_the_recipe_and_exits_1_on_an_error(tmp_path: Path) -> None:
    """The installed `sugar check`: the event and its finding, exit 1; --json parses; a clean recipe exits 0."""
    sugar = str(resolve_executable("ros_sugar_monitor", "sugar"))
    bad = _recipe(tmp_path, "(level.msg.data < 5.0) & (level.msg.data > 10.0)", name="bad_recipe")
    out = subprocess.run([sugar, "check", str(bad)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1, out.stderr
    assert "event 'low': (/level.data < 5.0) & (/level.data > 10.0)" in out.stdout
    assert "error   [never-true] event 'low': its condition can never be true" in out.stdout
    out = subprocess.run([sugar, "check", "--json", str(_recipe(tmp_path))], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    data = json.loads(out.stdout)
    assert data["errors"] == 0 and data["mode"] == "multi-process"


def test_a_polled_event_is_described_and_left_to_its_function() -> None:
    """An event polled from a function (check_rate=) is described as such; no condition finding concerns it."""
    from ros_sugar_monitor.cli.findings import describe

    polled = Event(note, check_rate=2.0, name="polled")
    launcher = _launcher({polled: Action(note), Event(LEVEL.msg.data < 5.0, name="low"): Action(note)})
    assert [f for f in findings(launcher.recipe) if f.event == "polled"] == []
    assert describe(launcher.recipe)["events"][0]["condition"] == "polled: test_cli_check:note() at 2 Hz"


def test_topics_an_action_reads_are_listed_under_its_event() -> None:
    """An argument from a topic the condition does not read: listed as read by the actions (the Monitor
    subscribes to it too), in the text and the JSON; the condition's own topic is not listed twice."""
    import io

    from ros_sugar_monitor.cli.check import _text
    from ros_sugar_monitor.cli.findings import describe

    odom = Topic(name="/odom", msg_type="nav_msgs/msg/Odometry", data_timeout=0.5)
    event = Event(LEVEL.msg.data < 5.0, name="low")
    launcher = _launcher({event: [Action(note, args=(odom.msg.pose.pose.position.x,)),
                                  Action(note, args=(LEVEL.msg.data,))]})
    data = {"recipe": "r.py", "loaded": True, "launcher": "recipe()", **describe(launcher.recipe), "findings": [],
            "errors": 0, "warnings": 0}
    (described,) = data["events"]
    assert described["action_topics"] == [{"name": "/odom", "type": "nav_msgs/msg/Odometry", "data_timeout": 0.5}]
    out = io.StringIO()
    _text(data, out)
    assert "    read by its actions (subscribed too): /odom (nav_msgs/msg/Odometry, data_timeout 0.5 s)" \
        in out.getvalue(), out.getvalue()
