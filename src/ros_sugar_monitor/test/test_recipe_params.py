"""A recipe as the parameters of the `monitor` and `component` executables: contents, round trip, refusals.
Pure: no ROS graph (the params files are read back with PyYAML; the real-process tests read them through rcl)."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path
from typing import Any

import pytest
import yaml  # type: ignore[import-untyped]
from std_msgs.msg import Float32

from ros_sugar import actions
from ros_sugar.core import Action, ComponentFallbacks, Event, Fallback
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import BaseComponentConfig
from ros_sugar.core.fallbacks import ComponentFallbacks as CF
from ros_sugar.io import Topic
from ros_sugar_monitor._parameter_reader import misspelled_parameters
from ros_sugar_monitor.recipe_params import (
    InvalidRecipe,
    class_ref,
    normalize_events_actions,
    recipe_params,
    unguarded_bringup,
    write_params_file,
)

BATTERY = Topic(name="/battery_level", msg_type=Float32)


def alarm(level: float) -> None:
    """A module-level function: an importable event action."""


def _recipe() -> tuple[list[BaseComponent], list[tuple[Event, list[Action]]], Event]:
    lidar = BaseComponent("lidar_driver", config=BaseComponentConfig(loop_rate=20.0))
    lidar.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(
        [Action(lidar.broadcast_status), Action(lidar.restart)], max_retries=3))
    navigator = BaseComponent("navigator", inputs=[BATTERY])
    low = Event(BATTERY.msg.data < 10.0, on_change=True, name="low_battery")
    pairs = normalize_events_actions({low: [Action(alarm, args=(BATTERY.msg.data,)), Action(navigator.stop),
                                            actions.stop(component=navigator)]})
    return [lidar, navigator], pairs, low


def test_monitor_params_carry_events_actions_allowlist_and_components() -> None:
    """The Monitor gets every event, its actions by event id, the functions they name, and each component."""
    components, pairs, low = _recipe()
    params = recipe_params(components, pairs).monitor.params
    assert set(params) == {"events", "actions", "allowed_functions", "components"}
    [event] = [Event.from_dict(e) for e in json.loads(params["events"])]
    assert (event.id, event.name, event.on_change) == (low.id, "low_battery", True)
    allowed = json.loads(params["allowed_functions"])
    assert allowed == [f"{__name__}:alarm"]
    loaded = [Action.from_dict(a, allowed_functions=allowed) for a in json.loads(params["actions"])[low.id]]
    assert [a.label for a in loaded] == [f"{__name__}:alarm", "navigator.stop", "stop"]
    assert json.loads(params["components"]) == {"lidar_driver": {"heartbeat_timeout": 1.0},
                                                "navigator": {"heartbeat_timeout": 1.0}}


def test_component_params_carry_class_config_topics_and_fallbacks() -> None:
    """Each component gets module:Class, its config, inputs/outputs and fallbacks, all loadable again."""
    components, pairs, _ = _recipe()
    recipe = recipe_params(components, pairs)
    lidar = recipe.component("lidar_driver").params
    assert lidar["component_class"] == "ros_sugar.core.base_component:BaseComponent"
    assert BaseComponentConfig.from_dict(json.loads(lidar["config"])).loop_rate == 20.0
    fallbacks = CF.from_dict(json.loads(lidar["fallbacks"]), allowed_functions=json.loads(lidar["allowed_functions"]))
    assert fallbacks.on_algorithm_fail is not None
    assert [a.label for a in fallbacks.on_algorithm_fail.action] == ["lidar_driver.broadcast_status",
                                                                      "lidar_driver.restart"]
    navigator = recipe.component("navigator").params
    assert [Topic.from_dict(t).name for t in json.loads(navigator["inputs"])] == ["/battery_level"]
    assert json.loads(navigator["outputs"]) == []


def test_params_file_round_trips_through_a_ros_yaml_reader(tmp_path: Path) -> None:
    """Every value comes back as the same string, non-ASCII and quotes included, under /ns/node."""
    components, pairs, low = _recipe()
    params = {**recipe_params(components, pairs).monitor.params,
              "tricky": json.dumps({"msg": 'say "hi" \\ \u00e9\u20ac \U0001f600: - [x]'}, ensure_ascii=False)}
    path = write_params_file(tmp_path / "monitor.yaml", "monitor", params, namespace="robot1")
    values = yaml.safe_load(path.read_text(encoding="utf-8"))["/robot1/monitor"]["ros__parameters"]
    assert values == params
    assert Event.from_json(json.dumps(json.loads(values["events"])[0])).id == low.id


def test_a_lambda_action_is_refused_naming_the_event() -> None:
    """A lambda cannot cross a process boundary: one line naming the event."""
    components, _, _ = _recipe()
    low = Event(BATTERY.msg.data < 10.0, name="low_battery")
    with pytest.raises(InvalidRecipe) as err:
        recipe_params(components, normalize_events_actions({low: Action(lambda: None)}))
    text = str(err.value)
    assert "\n" not in text and text.startswith("event 'low_battery': ") and "lambda" in text


def test_a_closure_fallback_is_refused_naming_the_component() -> None:
    """A local function as a fallback: refused, naming the component."""
    def local() -> bool:
        return True

    nav = BaseComponent("navigator", fallbacks=ComponentFallbacks(on_any_fail=Fallback(Action(local))))
    with pytest.raises(InvalidRecipe, match=r"^component 'navigator' fallbacks: .*closure"):
        recipe_params([nav], [])


def test_duplicate_names_and_the_monitors_name_are_refused() -> None:
    """Two components of one name, or one named 'monitor': refused, naming it."""
    with pytest.raises(InvalidRecipe, match="component 'nav' is added twice"):
        recipe_params([BaseComponent("nav"), BaseComponent("nav")], [])
    with pytest.raises(InvalidRecipe, match="component 'monitor' has the name of the Monitor node"):
        recipe_params([BaseComponent("monitor")], [])


def test_a_method_of_a_component_not_added_is_refused() -> None:
    """An event action on a component that is not in the recipe: refused, naming event and component."""
    ghost = BaseComponent("ghost")
    low = Event(BATTERY.msg.data < 10.0, name="low_battery")
    with pytest.raises(InvalidRecipe, match=r"^event 'low_battery': action 'ghost.stop' .*not added"):
        recipe_params([BaseComponent("navigator")], normalize_events_actions({low: Action(ghost.stop)}))


class Undecorated(BaseComponent):
    def go(self) -> bool:  # not a @component_action
        return True


@pytest.mark.parametrize("multiprocessing", [False, True], ids=["threaded", "multiprocess"])
def test_an_undecorated_method_is_refused_the_same_in_both_modes(multiprocessing: bool) -> None:
    """Action(nav.go) where go is no @component_action: check() refuses it in both modes, with one message
    (multi-process check() accepted it, then every firing failed at execute_method)."""
    from ros_sugar_monitor import Launcher

    nav = Undecorated("nav")
    launcher = Launcher()
    launcher.add_pkg(components=[nav], events_actions={Event(BATTERY.msg.data < 10.0, name="low"): Action(nav.go)},
                     multiprocessing=multiprocessing)
    with pytest.raises(InvalidRecipe, match=r"^event 'low': action 'nav.go': component 'nav' has no "
                                            r"@component_action 'go' \(decorate the method"):
        launcher.check()


def test_a_class_defined_in_a_function_is_refused() -> None:
    """A class another process cannot import: refused, naming the component."""
    class Local(BaseComponent):
        pass

    with pytest.raises(InvalidRecipe, match=r"^component 'x': class .*Local' is defined inside a function"):
        recipe_params([Local("x")], [])


def _fake_main(monkeypatch: pytest.MonkeyPatch, path: Path) -> type[BaseComponent]:
    main = types.ModuleType("__main__")
    main.__file__ = str(path)
    monkeypatch.setitem(sys.modules, "__main__", main)
    cls: Any = type("Robot", (BaseComponent,), {"__module__": "__main__", "__qualname__": "Robot"})
    return cls  # type: ignore[no-any-return]


def test_a_class_of_a_guarded_recipe_file_is_loaded_by_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A class in __main__ of a recipe whose bringup is guarded: 'recipe:Class' with the file's directory."""
    recipe = tmp_path / "my_recipe.py"
    recipe.write_text("launcher = None\ndef main():\n    launcher.bringup()\n"
                      "if __name__ == '__main__':\n    launcher.bringup()\n")
    cls = _fake_main(monkeypatch, recipe)
    assert class_ref(cls, "robot") == ("my_recipe:Robot", (str(tmp_path),))


def test_an_unguarded_recipe_file_is_refused_naming_the_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A class in __main__ of a recipe that brings the system up at import: refused, naming file and line."""
    recipe = tmp_path / "bad_recipe.py"
    recipe.write_text("import x\nlauncher = x.Launcher()\nlauncher.bringup()\n")
    cls = _fake_main(monkeypatch, recipe)
    with pytest.raises(InvalidRecipe, match=r"bad_recipe.py:3 brings the system up at import: guard"):
        recipe_params([cls("robot")], [])


def test_unguarded_bringup_sees_through_other_blocks() -> None:
    """A bringup inside try/with/for at module level counts; one in a function or a main guard does not."""
    assert unguarded_bringup("try:\n    l.bringup()\nexcept Exception:\n    pass\n") == 2
    assert unguarded_bringup("if __name__ == '__main__':\n    l.bringup()\nelse:\n    l.start()\n") == 4
    assert unguarded_bringup("def f():\n    l.bringup()\nif '__main__' == __name__:\n    l.bringup()\n") is None


def test_events_actions_must_map_events_to_actions() -> None:
    """A key that is not an Event, or a value that is not an Action: refused, naming it."""
    with pytest.raises(InvalidRecipe, match="keys must be Events"):
        normalize_events_actions({"low": Action(alarm)})  # type: ignore[dict-item]
    low = Event(BATTERY.msg.data < 10.0, name="low_battery")
    with pytest.raises(InvalidRecipe, match="event 'low_battery': expected an Action"):
        normalize_events_actions({low: [alarm]})  # type: ignore[list-item]


def test_a_misspelled_parameter_is_named_with_the_one_it_resembles() -> None:
    """'fallbaks' and 'confg' (silently ignored: the component ran without them) get a line each naming
    the parameter meant; the known ones, a component's own (`max_speed`) and ROS's are not named."""
    known = ("component_class", "config", "inputs", "outputs", "fallbacks", "allowed_functions")
    given = ["fallbaks", "confg", "config", "max_speed", "use_sim_time", "inptus"]
    assert misspelled_parameters(given, known) == [
        "parameter 'confg' is not one this node reads (did you mean 'config'?); it is ignored",
        "parameter 'fallbaks' is not one this node reads (did you mean 'fallbacks'?); it is ignored",
        "parameter 'inptus' is not one this node reads (did you mean 'inputs'?); it is ignored",
    ]
