"""Spellings Sugarcoat's users meet in its downstream docs: accepted with one warning naming Sugar's spelling,
or refused with it named. Each works as the current spelling does (the fallback set is the same)."""

from __future__ import annotations

import logging

import pytest

from ros_sugar.core import Action, Fallback
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.errors import InvalidAction, UnknownField
from ros_sugar.io import Topic
from ros_sugar.utils import component_action
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.recipe_params import InvalidRecipe


class Driver(BaseComponent):
    @component_action
    def reset(self) -> bool:
        return True


def test_launcher_on_fail_by_action_name_sets_every_components_fallback(caplog: pytest.LogCaptureFixture) -> None:
    """launcher.on_fail(action_name="restart", max_retries=3): every component, added before or after, gets
    on_any_fail = its own restart x3, as component.on_fail(Action(component.restart), max_retries=3) gives;
    one warning names that spelling."""
    caplog.set_level(logging.WARNING)
    nav, lidar = Driver("nav"), Driver("lidar")
    launcher = Launcher()
    launcher.add_pkg(components=[nav])
    launcher.on_fail(action_name="restart", max_retries=3)
    launcher.add_pkg(components=[lidar])
    for component in (nav, lidar):
        fallback = component.fallbacks.on_any_fail
        assert fallback is not None and fallback.max_retries == 3
        assert [a.label for a in fallback.action] == [f"{component.component_name}.restart"]
    (line,) = [r.getMessage() for r in caplog.records if "Launcher.on_fail" in r.getMessage()]
    assert "Sugar's is per component: component.on_fail(Action(component.restart), max_retries=3)" in line


def test_launcher_on_fail_with_an_unknown_action_is_refused() -> None:
    launcher = Launcher()
    nav = Driver("nav")
    launcher.add_pkg(components=[nav])
    before = nav.fallbacks
    with pytest.raises(InvalidRecipe, match=r"component 'nav' has no @component_action 'teleport'"):
        launcher.on_fail(action_name="teleport")
    assert nav.fallbacks == before


@pytest.mark.parametrize("setter", ["on_fail", "on_system_fail", "on_component_fail", "on_algorithm_fail",
                                    "on_giveup"])
def test_fallback_equals_action_is_accepted_with_a_warning(setter: str, caplog: pytest.LogCaptureFixture) -> None:
    """component.on_component_fail(fallback=Action(...), max_retries=2): the same Fallback as action=; one
    warning naming action=; both at once is refused."""
    caplog.set_level(logging.WARNING)
    old, new = Driver("old"), Driver("new")
    getattr(old, setter)(fallback=Action(old.reset), max_retries=2)
    getattr(new, setter)(action=Action(new.reset), max_retries=2)
    slot = "on_any_fail" if setter == "on_fail" else setter
    got, want = getattr(old.fallbacks, slot), getattr(new.fallbacks, slot)
    assert isinstance(got, Fallback) and got.max_retries == want.max_retries == 2
    assert [a.name for a in got.action] == [a.name for a in want.action] == ["reset"]
    (line,) = [r.getMessage() for r in caplog.records if "fallback=" in r.getMessage()]
    assert f"{setter}(fallback=...) is Sugarcoat's spelling; Sugar's is {setter}(action=...)" in line
    with pytest.raises(InvalidAction, match="give action= or fallback=, not both"):
        getattr(old, setter)(Action(old.reset), fallback=Action(old.reset))


def test_length_of_a_sequence_is_refused_naming_the_spelling() -> None:
    """`labels.length() > 0` (a sequence field): refused, naming `!= []`; a string field too."""
    detections = Topic(name="/detections", msg_type="std_msgs/msg/Int32MultiArray")
    with pytest.raises(UnknownField, match=r"'/detections.data': `.length\(\)` is not a Sugar condition; .*`!= \[\]`"):
        detections.msg.data.length()  # type: ignore[operator]
    name = Topic(name="/name", msg_type="std_msgs/msg/String")
    with pytest.raises(UnknownField, match=r"`.length\(\)` is not a Sugar condition"):
        name.msg.data.length()  # type: ignore[operator]
    assert (detections.msg.data != []).evaluate({"/detections": detections.msg_type(data=[1])})
