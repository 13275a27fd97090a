"""HealthStatus (levels, sources, listeners) and BaseComponentConfig validation."""

from __future__ import annotations

import pytest

from ros_sugar.core import BaseComponentConfig, HealthStatus, StatusLevel
from ros_sugar.core.config import Backoff
from ros_sugar.core.status import StatusSnapshot
from ros_sugar.errors import InvalidConfig


def test_levels_and_sources_and_clearing() -> None:
    """Each setter sets its level and sources; set_healthy clears every source list."""
    status = HealthStatus("lidar")
    seen: list[StatusSnapshot] = []
    status.subscribe(seen.append)
    status.set_fail_algorithm(algorithm_names=["slam"])
    assert status.level is StatusLevel.FAILURE_ALGORITHM_LEVEL and status.snapshot.algorithms == ("slam",)
    status.set_fail_component()
    assert status.snapshot.components == ("lidar",)  # defaults to the component itself
    status.set_fail_system(topic_names=["/scan"], component_names=["driver"])
    assert (status.snapshot.topics, status.snapshot.components) == (("/scan",), ("driver",))
    status.set_failure(msg="??")
    assert status.level is StatusLevel.GENERAL_FAILURE
    status.set_healthy()
    snap = status.snapshot
    assert status.is_healthy and snap.topics == snap.components == snap.algorithms == () and snap.msg == ""
    assert [s.level for s in seen] == [1, 2, 3, 4, 0]


def test_listeners_hear_changes_only() -> None:
    """Setting the same state twice notifies once."""
    status = HealthStatus("x")
    seen: list[StatusSnapshot] = []
    status.subscribe(seen.append)
    status.set_fail_algorithm(algorithm_names=["a"])
    status.set_fail_algorithm(algorithm_names=["a"])
    status.set_healthy()
    status.set_healthy()
    assert len(seen) == 2


def test_source_names_must_be_strings() -> None:
    """A non-string source is a TypeError."""
    with pytest.raises(TypeError, match="algorithm_names must be strings"):
        HealthStatus("x").set_fail_algorithm(algorithm_names=[1])  # type: ignore[list-item]


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"loop_rate": 0}, "loop_rate must be a finite number > 0"),
    ({"loop_rate": float("nan")}, "loop_rate must be a finite number > 0 and <= 9223372036, got nan"),
    ({"action_timeout": float("nan")}, "action_timeout must be a finite number > 0"),
    ({"fallback_backoff": {"initial": float("nan")}}, "initial must be a finite number > 0"),
    ({"status_rate": -1}, "status_rate"),
    ({"loop_rate": "fast"}, "loop_rate"),
    ({"status_rate": 1.0, "heartbeat_timeout": 1.0}, "shorter than two heartbeats"),
    ({"fallback_backoff": 3}, "fallback_backoff must be a Backoff"),
    ({"fallback_backoff": {"initial": 1, "speed": 2}}, "fallback_backoff"),
    ({"loop_rate": 10**400}, "loop_rate must be a finite number > 0 and <= 9223372036, got 1000000000"),
    ({"loop_rate": 10**5000}, "loop_rate must be a finite number > 0 and <= 9223372036, got <int of 5001 digits>"),
    ({"loop_rate": float("inf")}, "loop_rate must be a finite number"),
    ({"step_timeout": float("inf")}, "step_timeout must be a finite number"),
    ({"action_timeout": 1e13}, "action_timeout must be a finite number > 0 and <= 9223372036, got 10000000000000.0"),
    ({"fallback_backoff": {"factor": 10**400}}, "factor must be a finite number >= 1"),
    # no range check stands in for these two (nan < 1 and inf < 1 are both False): only the NaN check does
    ({"fallback_backoff": {"factor": float("nan")}}, "factor must be a finite number >= 1, got nan"),
    ({"fallback_backoff": {"factor": float("inf")}}, "factor must be a finite number >= 1, got inf"),
])
def test_bad_config_is_named(kwargs: dict[str, object], fragment: str) -> None:
    """Configuration outside its domain is an InvalidConfig naming the field."""
    with pytest.raises(InvalidConfig, match=fragment):
        BaseComponentConfig(**kwargs)  # type: ignore[arg-type]


def test_config_round_trips_through_dict() -> None:
    """to_dict/from_dict keep every field; unknown fields are refused."""
    config = BaseComponentConfig(loop_rate=20, status_rate=10, heartbeat_timeout=0.5,
                                 fallback_backoff=Backoff(initial=0.2, factor=3, max_delay=2))
    assert BaseComponentConfig.from_dict(config.to_dict()) == config
    with pytest.raises(InvalidConfig, match="unknown config field"):
        BaseComponentConfig.from_dict({"loop_hz": 3})


def test_the_back_off_never_overflows() -> None:
    """A huge factor caps at max_delay instead of overflowing float arithmetic in the fallback tick."""
    backoff = Backoff(initial=0.1, factor=1e308, max_delay=5.0)
    assert [backoff.delay(k) for k in (1, 2, 3, 100)] == [0.1, 5.0, 5.0, 5.0]


def test_config_from_a_dict_with_non_string_keys_is_refused() -> None:
    """Keys that are not strings are a clear InvalidConfig, not a TypeError from deep inside."""
    with pytest.raises(InvalidConfig, match="an object with string keys"):
        BaseComponentConfig.from_dict({1: 2, "x": 3})
