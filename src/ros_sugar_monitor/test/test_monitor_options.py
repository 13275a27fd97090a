"""MonitorOptions: one value from the Launcher to the Monitor, in both modes, checked once."""

from __future__ import annotations

import json
from pathlib import Path

import attrs
import pytest

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.errors import InvalidConfig, SerializationError
from ros_sugar_monitor import Launcher, Monitor
from ros_sugar_monitor._monitor_params import monitor_arguments
from ros_sugar_monitor.health import RestartPolicy
from ros_sugar_monitor.monitor_options import PARAMETERS, MonitorOptions
from ros_sugar_monitor.recipe_params import InvalidRecipe


def test_every_option_goes_through_the_params_file_and_back(tmp_path: Path) -> None:
    """to_params -> from_params is the identity for every field set away from its default, and the
    defaults write nothing (the params file holds what the recipe chose)."""
    options = MonitorOptions(health_policy=RestartPolicy(max_retries=1), action_timeout=2.5,
                             record=str(tmp_path / "r.mcap"), record_chunk_seconds=0.5, log_level="WARN",
                             hosts={"arm": "arm_pc"}, inline_budget=0.002)
    params = options.to_params()
    assert sorted(params) == sorted(PARAMETERS) == sorted(f.name for f in attrs.fields(MonitorOptions))
    assert MonitorOptions.from_params(params) == options
    assert MonitorOptions().to_params() == {} and MonitorOptions.from_params({}) == MonitorOptions()
    assert json.loads(params["log_level"]) == "warn"


@pytest.mark.parametrize(("values", "fragment"), [
    ({"action_timeout": 0}, "action_timeout must be seconds > 0, got 0"),
    ({"action_timeout": 1e300}, "action_timeout must be seconds > 0, got 1e"),
    ({"action_timeout": True}, "action_timeout must be seconds > 0, got True"),
    ({"log_level": "loud"}, "log_level 'loud' is not one of debug, info, warn, error, fatal"),
    ({"inline_budget": -0.1}, "inline_budget must be seconds >= 0, got -0.1"),
    ({"inline_budget": 6.0}, r"inline_budget must be below action_timeout \(5 s\), got 6"),
    ({"health_policy": {"max_retries": 1}}, "health_policy must be a RestartPolicy"),
])
def test_a_bad_option_is_refused_the_same_way_wherever_it_is_given(values: dict[str, object], fragment: str) -> None:
    """The one validator, told by each entry point with its own prefix and error type."""
    with pytest.raises(InvalidConfig, match=fragment):
        MonitorOptions(**values)  # type: ignore[arg-type]
    with pytest.raises(InvalidRecipe, match=f"^Launcher: {fragment}"):
        MonitorOptions.checked("Launcher", InvalidRecipe, **values)
    if "health_policy" not in values:  # JSON is decoded into a RestartPolicy: test_monitor_setup tests that
        with pytest.raises(SerializationError, match=f"^monitor parameters: {fragment}"):
            MonitorOptions.from_params({k: json.dumps(v) for k, v in values.items()})


def test_the_default_inline_budget_fits_any_action_timeout() -> None:
    """A short action_timeout alone is not refused for an inline_budget the user never gave: the default shrinks
    to half the timeout; one given is checked as given."""
    assert MonitorOptions(action_timeout=0.001).inline_budget == 0.0005
    assert MonitorOptions(action_timeout=1.0).inline_budget == 0.001
    with pytest.raises(InvalidConfig, match="inline_budget must be below action_timeout"):
        MonitorOptions(action_timeout=0.01, inline_budget=0.02)


def test_options_and_their_separate_keywords_are_not_mixed() -> None:
    with pytest.raises(InvalidRecipe, match="give them there, not beside it"):
        Launcher(monitor=MonitorOptions(), monitor_log_level="warn")
    with pytest.raises(InvalidRecipe, match="give them there, not beside it"):  # a default value given is given
        Launcher(monitor=MonitorOptions(record_chunk_seconds=5.0), record_chunk_seconds=1.0)
    with pytest.raises(InvalidConfig, match="beside action_timeout"):
        Monitor("m", options=MonitorOptions(action_timeout=2.0), action_timeout=5.0)
    with pytest.raises(InvalidConfig, match="options must be a MonitorOptions"):
        Monitor("m", options=MonitorOptions(), action_timeout=1.0)
    with pytest.raises(InvalidRecipe, match="monitor must be a MonitorOptions"):
        Launcher(monitor={"action_timeout": 1.0})


@pytest.mark.parametrize("multiprocessing", [False, True], ids=["threaded", "multi_process"])
def test_the_action_timeout_is_settable_from_the_launcher(multiprocessing: bool) -> None:
    """Launcher(monitor=MonitorOptions(action_timeout=...)) reaches the Monitor in both modes: threaded, the
    Monitor the run builds; multi-process, the Monitor its parameters make (as the executable does)."""
    launcher = Launcher(monitor=MonitorOptions(action_timeout=0.75))
    launcher.add_pkg(components=[BaseComponent("opt_worker")], multiprocessing=multiprocessing)
    params = launcher.check()
    if multiprocessing:
        assert params is not None
        monitor = Monitor("m", **monitor_arguments(params.monitor.params))
    else:
        assert params is None
        monitor = launcher.recipe.threaded_monitor()
    assert monitor.action_timeout == 0.75 and monitor.options.action_timeout == 0.75
