"""Sugarcoat's own scenario tests, ported (`sugarcoat_recipe`), run as a user runs them, in both modes, through
`Launcher.start()`/`stop()`: every effect observed from outside (the worker's records, through execute_method
or on the instance; the Monitor's EventTraces; the worker's status topic)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any, cast

import pytest
import sugarcoat_recipe as sc
from e2e_probe import WAIT, GraphProbe
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32, Float64MultiArray

from ros_sugar import actions
from ros_sugar.core import Event
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.recipe_params import InvalidRecipe
from ros_sugar_msgs.msg import ComponentStatus

_HERE = Path(__file__).resolve().parent
ARRAY_EVENTS = ("on_any", "equal", "different", "less", "greater", "contains_any", "contains_all", "on_change")


class Probe(GraphProbe):
    def __init__(self, node: Node) -> None:
        super().__init__(node)
        self.array = self.publisher(Float64MultiArray, sc.float_array.name)
        self.level = self.publisher(Float32, sc.level.name)
        self.status = Recorder(node, ComponentStatus, f"/{sc.WORKER}/status")


@pytest.fixture
def probe(ros_context: Context, importable_here: None) -> Iterator[Probe]:
    """The observer; this directory on the children's PYTHONPATH (sugarcoat_recipe)."""
    node = Node("sugarcoat_probe", context=ros_context)
    probe = Probe(node)
    with Spinning(ros_context, node):
        yield probe
    node.destroy_node()


def _records(probe: Probe, launcher: Launcher, worker: sc.Worker) -> list[list[Any]]:
    records = probe.call(sc.WORKER, "recorded") if launcher.multiprocessing else worker.values
    return cast("list[list[Any]]", list(records))


def _tagged(records: list[list[Any]], tag: str) -> list[Any]:
    return [v[1] for v in records if v[0] == tag]


def _wait_records(probe: Probe, launcher: Launcher, worker: sc.Worker, tag: str, count: int) -> list[Any]:
    found: list[Any] = wait_for(lambda: len(got := _tagged(_records(probe, launcher, worker), tag)) >= count and got,
                                WAIT, what=f"{count} record(s) '{tag}'")
    return found


@pytest.mark.parametrize("multiprocessing", [True, False], ids=["multiprocess", "threaded"])
def test_sugarcoat_scenarios_run_unchanged(multiprocessing: bool, probe: Probe) -> None:
    """Simple events on the alternating array and on the status topic, composed events with a Topic leaf, the
    publish_message chain with a single non-tuple arg, a generic event, execute_method's every return kind and
    the fallback setters: each observed as its effect."""
    launcher, worker = sc.build(multiprocessing=multiprocessing, activation_timeout=WAIT)
    try:
        launcher.start()
        probe.wait_subscribed()
        assert probe.state(sc.WORKER) == "active"
        # the worker's status topic: OnAny once (handle_once)
        assert _wait_records(probe, launcher, worker, "status_any", 1) == [None]

        # the alternating Float64MultiArray: FIRST, SECOND, FIRST, SECOND; each waited for through on_any
        for i, values in enumerate((sc.FIRST, sc.SECOND, sc.FIRST, sc.SECOND)):
            probe.array.publish(Float64MultiArray(data=values))
            _wait_records(probe, launcher, worker, "on_any", i + 1)
        wait_for(lambda: len(_tagged(_records(probe, launcher, worker), "parsed")) >= 2, WAIT, what="two chains")
        records = _records(probe, launcher, worker)
        got = {tag: _tagged(records, tag) for tag in ARRAY_EVENTS}
        assert got == {"on_any": [1.0, 5.0, 1.0, 5.0], "equal": [1.0, 1.0], "different": [5.0, 5.0],
                       "less": [1.0, 1.0], "greater": [5.0, 5.0], "contains_any": [1.0, 1.0],
                       "contains_all": [5.0, 5.0], "on_change": [5.0, 5.0]}, records
        # status & (array == FIRST): on each rise (the status is fresh throughout); ~(array == FIRST) & (a | b)
        assert _tagged(records, "composed") == [1.0, 1.0], records
        assert _tagged(records, "composed_not") == [5.0, 5.0], records
        # the chain: SECOND -> publish_message(/sc/chained, 0.75) -> chain_end -> test_parsing_from_topic(0.75)
        assert _tagged(records, "parsed") == [sc.CHAINED_VALUE, sc.CHAINED_VALUE], records

        # execute_method: every kind of return, through an event (traces) and called directly
        traces = probe.wait_fired("kinds", 2 * (len(sc.RETURN_KINDS) + 1))
        firings: dict[tuple[int, int], list[Any]] = {}  # the two firings' actions may interleave: one per stamp
        for t in traces:
            firings.setdefault((t.trigger_stamp.sec, t.trigger_stamp.nanosec), []).append(t)
        assert len(firings) == 2, traces
        for kinds in firings.values():
            assert [(t.action_name, t.success) for t in kinds] == [
                (f"{sc.WORKER}.returns_{kind}", kind != "false") for kind in sc.RETURN_KINDS
            ] + [(f"{sc.WORKER}.raises", False)], kinds
            assert "on purpose" in kinds[-1].outcome, kinds[-1]
        answers = {kind: probe.execute(sc.WORKER, f"returns_{kind}") for kind in sc.RETURN_KINDS}
        assert {k: (a.success, a.response_json) for k, a in answers.items()} == {
            "none": (True, "null"), "true": (True, "true"), "false": (False, "false"), "int": (True, "42"),
            "str": (True, '"hello"'), "dict": (True, '{"a": 1, "b": [1, 2]}')}, answers
        assert answers["false"].error_msg == "'returns_false' returned False"
        raised = probe.execute(sc.WORKER, "raises")
        assert not raised.success and "ValueError: on purpose" in raised.error_msg, raised.error_msg

        # generic events: level_is_high / level_is_low(/sc/level.data), polled at 20 Hz, on_change: one firing
        # per rise, however many checks see the same value meanwhile
        for value, tag, count in ((1.0, "low", 1), (7.0, "high", 1), (2.0, "low", 2), (9.0, "high", 2)):
            probe.level.publish(Float32(data=value))
            _wait_records(probe, launcher, worker, tag, count)
        records = _records(probe, launcher, worker)
        assert (_tagged(records, "high"), _tagged(records, "low")) == ([7.0, 9.0], [1.0, 2.0]), records

        # fallbacks set with on_algorithm_fail / on_giveup: the failure is seen on the status topic (an event on
        # it fires), recover() fails once, then succeeds, and the status is HEALTHY again
        failed = probe.execute(sc.WORKER, "fail_algorithm")
        assert failed.success and failed.response_json == "true", failed
        assert _wait_records(probe, launcher, worker, "status_failed", 1) == [
            ComponentStatus.STATUS_FAILURE_ALGORITHM_LEVEL]
        assert _wait_records(probe, launcher, worker, "recover", 2) == [1, 2]
        wait_for(lambda: (s := probe.status.snapshot()) and s[-1].status == ComponentStatus.STATUS_HEALTHY, WAIT,
                 what="the worker HEALTHY again")
        assert _tagged(_records(probe, launcher, worker), "gave_up") == []
    finally:
        launcher.stop()


def test_a_lambda_check_is_refused_in_multiprocess_mode_before_anything_starts() -> None:
    """Event(lambda, check_rate=) in a multi-process recipe: one InvalidRecipe line naming the event; no
    process started (threaded mode takes it)."""
    launcher = Launcher()
    launcher.add_pkg(components=[sc.Worker()], multiprocessing=True,
                     events_actions={Event(lambda: True, check_rate=2.0, name="always"): actions.log(msg="x")})
    with pytest.raises(InvalidRecipe) as err:
        launcher.start()
    assert str(err.value).count("\n") == 0
    assert "event 'always'" in str(err.value) and "lambda" in str(err.value), err.value
    assert launcher.process(sc.WORKER) is None and launcher.process("monitor") is None
