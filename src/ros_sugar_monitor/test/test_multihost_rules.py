"""The rules of a recipe across hosts that need no second host: pure logic with time passed in, the recipe's
refusals, and a Launcher refused when a host's agent does not answer (test_multihost.py has the two hosts)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import BaseComponentConfig
from ros_sugar.core.monitor_silence import MonitorSilence
from ros_sugar.errors import InvalidConfig
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.cli.check import report
from ros_sugar_monitor.health import Health, HealthWatch, RestartPolicy
from ros_sugar_monitor.host_requests import MAX_PARAMS_CHARS, RequestRefused, TokenBucket
from ros_sugar_monitor.host_requests import checked_params as _params
from ros_sugar_monitor.host_requests import checked_policy as _policy
from ros_sugar_monitor.monitor_options import MonitorOptions
from ros_sugar_monitor.partition import Partitions
from ros_sugar_monitor.recipe_params import InvalidRecipe
from ros_sugar_monitor.run_common import LaunchError
from ros_sugar_monitor.run_remote import HostWatch


# --- the agent's checks -------------------------------------------------------------------------------
def test_the_token_bucket_refuses_beyond_its_burst_and_refills_at_its_rate() -> None:
    bucket = TokenBucket(rate=10.0, burst=3, now=0.0)
    assert [bucket.take(0.0) for _ in range(4)] == [True, True, True, False]
    assert not bucket.take(0.05)  # half a token
    assert bucket.take(0.1)
    assert [bucket.take(10.0) for _ in range(4)] == [True, True, True, False]  # never more than the burst


@pytest.mark.parametrize("text, why", [
    ("x" * (MAX_PARAMS_CHARS + 1), "more than"),
    ("{not json", "not JSON"),
    ("[1]", "JSON object"),
    (json.dumps({"evil:\n  x": "1"}), "not a parameter"),
    (json.dumps({"config": 3}), "must be a string"),
    (json.dumps({"config": "{nope"}), "is not JSON"),
    (json.dumps({"component_class": "os:system('x')"}), "module:Class"),
])
def test_the_agent_refuses_params_it_cannot_trust(text: str, why: str) -> None:
    with pytest.raises(RequestRefused, match=why):
        _params(text)


def test_the_agent_takes_the_params_of_a_component() -> None:
    params = {"component_class": "multihost_components:Counter", "config": json.dumps({"loop_rate": 5.0})}
    assert _params(json.dumps(params)) == params
    assert _policy(json.dumps({"max_retries": 2, "backoff": {"initial": 0.1, "factor": 2.0, "max_delay": 1.0},
                               "stable_after": 3.0})).max_retries == 2
    with pytest.raises(RequestRefused, match="policy_json"):
        _policy(json.dumps({"max_retries": -1}))
    with pytest.raises(RequestRefused, match="policy_json"):
        _policy(json.dumps({"command": "sh"}))


# --- the Launcher's view of its hosts ------------------------------------------------------------------
def test_a_host_is_lost_when_its_agent_is_silent_past_the_timeout_and_back_when_heard() -> None:
    watch = HostWatch(["arm_pc"], timeout=3.0)
    assert watch.check(100.0) == []  # never heard: start() waits for it, nothing is lost yet
    assert watch.heard("arm_pc", "b1", 0.0) == []
    assert watch.check(2.9) == []
    assert watch.check(3.0) == ["arm_pc"]
    assert watch.check(9.0) == []  # once
    back = watch.heard("arm_pc", "b1", 9.5)
    assert len(back) == 1 and "back after 9.5 s" in back[0]
    assert "arm_pc" not in watch.lost
    restarted = watch.heard("arm_pc", "b2", 10.0)
    assert len(restarted) == 1 and "agent restarted" in restarted[0]
    assert watch.heard("elsewhere", "x", 10.0) == []


# --- the Monitor: unreachable, not dead -----------------------------------------------------------------
def test_a_silent_component_of_another_host_is_unreachable_and_never_restarted() -> None:
    policy = RestartPolicy(start_grace=1.0)
    watch = HealthWatch({"arm": 1.0, "local": 1.0}, started_at=0.0, policy=policy, remote=["arm"])
    for name in ("arm", "local"):
        watch.heard(name, 0, "", 0.5)
    verdicts = {v.component: v.health for v in watch.verdicts(2.0)}
    assert verdicts == {"arm": Health.UNREACHABLE, "local": Health.SILENT}
    assert [r.component for r in watch.due_restarts(2.0)] == ["local"]
    assert watch.due_restarts(30.0) == [] or all(r.component == "local" for r in watch.due_restarts(30.0))
    watch.heard("arm", 0, "", 31.0)
    assert watch.verdict("arm", 31.0).health is Health.ALIVE


def test_a_partition_episode_counts_what_it_refused_and_closes_once_heard() -> None:
    watch = HealthWatch({"arm": 1.0, "local": 1.0}, started_at=0.0, remote=["arm"])
    partitions = Partitions({"arm": "arm_pc"})
    watch.heard("arm", 0, "", 0.5)
    watch.heard("local", 0, "", 0.5)
    assert partitions.observe(watch.verdicts(1.0), 1.0, 1000.0) == []
    assert partitions.refuse("arm", "event 'tick' -> arm.wave") is None  # reachable: it runs
    [lost] = partitions.observe(watch.verdicts(1.6), 1.6, 1000.6)
    assert not lost.reachable and lost.host == "arm_pc" and lost.record.source == "partition"
    assert not lost.record.closed and "unreachable" in lost.record.trigger
    assert partitions.observe(watch.verdicts(1.7), 1.7, 1000.7) == []  # one episode, not one per check
    outcome = partitions.refuse("arm", "event 'tick' -> arm.wave")
    assert outcome is not None and outcome.startswith("unreachable")
    partitions.refuse("arm", "event 'tick' -> arm.wave")
    assert partitions.refuse("local", "event 'x' -> local.m") is None and partitions.refuse(None, "f") is None
    watch.heard("arm", 0, "", 5.0)
    [healed] = partitions.observe(watch.verdicts(5.0), 5.0, 1004.0)
    assert healed.reachable and healed.record is lost.record and healed.record.closed
    assert healed.record.state == "recovered"
    assert "after 3.4 s" in healed.record.detail and "2 action(s) refused" in healed.record.detail
    assert "arm.wave x2" in healed.record.detail
    assert partitions.refused_total == 2 and partitions.refuse("arm", "event 'tick' -> arm.wave") is None


def test_the_reverse_heartbeat_enters_the_safe_state_once_and_leaves_it_when_heard() -> None:
    silence = MonitorSilence(1.5, now=0.0)
    assert silence.check(1.4) is None
    assert silence.check(1.5) == "lost"  # a Monitor never heard is silent too
    assert silence.check(5.0) is None  # once
    assert silence.heard(5.1) == "back"
    assert silence.heard(5.2) is None and silence.check(6.0) is None
    assert silence.check(6.7) == "lost" and silence.entered == 2


def test_the_reverse_heartbeat_is_off_by_default_and_checked() -> None:
    assert BaseComponentConfig().monitor_timeout is None
    with pytest.raises(InvalidConfig, match="need monitor_timeout"):
        BaseComponentConfig(safe_state="hold")
    with pytest.raises(InvalidConfig, match="safe_state must be the name"):
        BaseComponentConfig(monitor_timeout=1.0, safe_state="os.system")
    config = BaseComponentConfig(monitor_timeout=1.0, safe_state="hold")
    assert BaseComponentConfig.from_dict(config.to_dict()) == config


# --- the recipe -------------------------------------------------------------------------------------------
def test_a_recipe_names_its_hosts_and_refuses_what_cannot_cross(tmp_path: Path) -> None:
    launcher = Launcher()
    with pytest.raises(InvalidRecipe, match="is not a host name"):
        launcher.add_pkg(components=[BaseComponent("a")], multiprocessing=True, host="arm pc")
    with pytest.raises(InvalidRecipe, match="needs multiprocessing=True"):
        launcher.add_pkg(components=[BaseComponent("a")], host="arm_pc")
    launcher.add_pkg(components=[BaseComponent("here")], multiprocessing=True)
    launcher.add_pkg(components=[BaseComponent("arm"), BaseComponent("gripper")], multiprocessing=True, host="arm_pc")
    assert launcher.recipe.components_by_host() == {"local": ["here"], "arm_pc": ["arm", "gripper"]}
    params = launcher.check()
    assert params is not None
    options = MonitorOptions.from_params(params.monitor.params)
    assert dict(options.hosts) == {"arm": "arm_pc", "gripper": "arm_pc"}
    config = tmp_path / "extra.yaml"
    config.write_text("{}\n")
    other = Launcher(config_file=str(config))
    other.add_pkg(components=[BaseComponent("arm")], multiprocessing=True, host="arm_pc")
    with pytest.raises(InvalidRecipe, match=r"config_file .* is a file of this host"):
        other.check()
    with pytest.raises(InvalidRecipe, match="host_timeout"):
        Launcher(host_timeout=0)


def test_sugar_check_lists_the_components_per_host(tmp_path: Path) -> None:
    recipe = tmp_path / "two_hosts.py"
    recipe.write_text("from ros_sugar.core.base_component import BaseComponent\n"
                      "from ros_sugar_monitor import Launcher\n"
                      "launcher = Launcher()\n"
                      "launcher.add_pkg(components=[BaseComponent('here')], multiprocessing=True)\n"
                      "launcher.add_pkg(components=[BaseComponent('arm')], multiprocessing=True, host='arm_pc')\n")
    data = report(str(recipe))
    assert data["hosts"] == {"local": ["here"], "arm_pc": ["arm"]}
    assert {c["name"]: c["host"] for c in data["components"]} == {"here": "local", "arm": "arm_pc"}


def test_start_is_refused_naming_the_host_whose_agent_does_not_answer(ros_domain: int) -> None:
    launcher = Launcher(host_timeout=1.0)
    launcher.add_pkg(components=[BaseComponent("arm")], multiprocessing=True, host="nowhere_pc")
    began = time.monotonic()
    with pytest.raises(LaunchError, match=r"host 'nowhere_pc' .*no agent answered within 1 s") as refused:
        launcher.start()
    assert time.monotonic() - began < 10.0
    assert "sugar host --name nowhere_pc" in str(refused.value)
    assert launcher.process("monitor") is None  # refused before any process started
