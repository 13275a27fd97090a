"""The recovery rules on a fake clock: verification window, episode back-off, intensity limit,
on_giveup's retries, and the episode records (ros_sugar.core.fallbacks, rules 3-8)."""

from __future__ import annotations

import itertools
import math
import re
from typing import Any

import attrs
import pytest

from ros_sugar.core import (
    Action,
    Backoff,
    BaseComponentConfig,
    ComponentFallbacks,
    Fallback,
    FallbackChain,
    StatusLevel,
)
from ros_sugar.core.config import RecoveryPolicy
from ros_sugar.core.recovery_record import EpisodeRecord
from ros_sugar.errors import InvalidAction, InvalidConfig

COMP = StatusLevel.FAILURE_COMPONENT_LEVEL
ALG = StatusLevel.FAILURE_ALGORITHM_LEVEL
OK = StatusLevel.HEALTHY
TICK = 0.02  # the component's fallback_rate of 50 Hz


def named(name: str, result: bool = True) -> Action:
    def act() -> bool:
        return result

    act.__qualname__ = name
    return Action(act)


restart, shutdown, notify, page = named("restart"), named("shutdown"), named("notify"), named("page")


@attrs.define
class Robot:
    """A component on a fake clock. A successful `restart` makes it healthy; the fault comes back
    `relapse` seconds later (None: it is fixed). `shutdown` leaves it inactive for good. Every
    record the chain publishes is kept (a copy of its state)."""

    fallbacks: ComponentFallbacks
    relapse: float | None
    policy: RecoveryPolicy = attrs.Factory(RecoveryPolicy)
    backoff: Backoff = attrs.Factory(lambda: Backoff(initial=0.1, factor=2.0, max_delay=5.0))
    results: dict[str, bool] = attrs.Factory(dict)
    ran: list[tuple[float, str]] = attrs.Factory(list)
    records: list[dict[str, Any]] = attrs.Factory(list)
    healthy_until: float = -math.inf
    active: bool = True
    chain: FallbackChain = attrs.field(init=False)

    def __attrs_post_init__(self) -> None:
        self.chain = FallbackChain(self.fallbacks, self.backoff, self.policy, component="worker",
                                   on_record=lambda r: self.records.append(r.to_dict()), wall=lambda: 0.0)

    def level(self, now: float) -> StatusLevel:
        return OK if self.active and now < self.healthy_until else COMP

    def run(self, start: float, until: float) -> None:
        now = start
        while now < until:
            action = self.chain.due(self.level(now), now, detail="step raised", can_act=self.active)
            if action is not None:
                name = action.name.split(":")[-1]
                self.ran.append((round(now, 6), name))
                ok = self.results.get(name, True)
                if ok and name == "restart":
                    self.healthy_until = now + (math.inf if self.relapse is None else self.relapse)
                if ok and name == "shutdown":
                    self.active = False
                self.chain.done(ok, now)
            now += TICK

    def names(self) -> list[str]:
        return [name for _, name in self.ran]

    def finals(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r["closed"]]


SEED = ComponentFallbacks(on_component_fail=Fallback([restart, shutdown], max_retries=3))


def test_the_seeds_example_with_a_persistent_fault_restarts_three_times_then_shuts_down_then_gives_up() -> None:
    """[restart, shutdown] x3, the fault back 0.1 s after each restart: exactly 3 restarts, 1 shutdown,
    the give-up, and nothing more over a minute (today: a restart every 20 ms, forever)."""
    robot = Robot(attrs.evolve(SEED, on_giveup=notify), relapse=0.1)
    robot.run(0.0, 60.0)
    assert robot.names() == ["restart"] * 3 + ["shutdown", "notify"]
    assert robot.chain.gave_up
    [final] = robot.finals()
    assert final["state"] == "gave_up" and final["episode"] == 1
    assert [a["outcome"] for a in final["attempts"]] == ["unverified"] * 3 + ["unverified", "succeeded"]
    assert re.fullmatch(r".*:restart x3 spent -> .*:shutdown", final["escalations"][0])
    assert "FAILURE_COMPONENT_LEVEL" in final["attempts"][0]["detail"]  # what failed inside the window
    assert "no fallback action can run -> give-up" in final["escalations"][1]


def test_a_fault_one_restart_fixes_is_one_restart_then_the_chain_is_rearmed() -> None:
    """The restart holds through verify_for: the episode is recovered, and the next fault starts the
    chain again from its top (after the episode back-off: it came soon)."""
    robot = Robot(SEED, relapse=None)
    robot.run(0.0, 10.0)
    assert robot.names() == ["restart"]
    [final] = robot.finals()
    assert final["state"] == "recovered" and [a["outcome"] for a in final["attempts"]] == ["verified"]
    assert not robot.chain.gave_up and robot.chain.record is None
    robot.healthy_until, robot.relapse = 10.0, None  # a new fault at t=10, fixed again by one restart
    robot.run(10.0, 20.0)
    assert robot.names() == ["restart", "restart"]
    assert robot.ran[1][0] == pytest.approx(11.0, abs=TICK)  # episode 2 within stable_after: 1 s back-off
    assert [r["state"] for r in robot.finals()] == ["recovered", "recovered"]


def test_without_the_verification_window_the_persistent_fault_loops() -> None:
    """verify_for=0 is Sugarcoat's rule and the old one: a True re-arms, so the retries are never
    spent. Shown here so that the window above is what stops it (the episode back-off and the
    intensity limit still bound it)."""
    robot = Robot(SEED, relapse=0.1, policy=RecoveryPolicy(verify_for=0, max_episodes=1000,
                                                           episode_backoff=Backoff(1e-9, 1.0, 1e-9)))
    robot.run(0.0, 5.0)
    assert robot.names().count("restart") > 20 and "shutdown" not in robot.names()


def test_an_action_that_returns_false_or_raises_uses_a_retry_as_before() -> None:
    """A failed attempt (no True) is judged at once: no window, the back-off spaces the retries."""
    robot = Robot(SEED, relapse=None, results={"restart": False, "shutdown": False})
    robot.run(0.0, 10.0)
    times = [t for t, name in robot.ran if name == "restart"]
    assert robot.names() == ["restart"] * 3 + ["shutdown"] * 3
    assert times == pytest.approx([0.0, 0.1, 0.3], abs=1.5 * TICK)  # back-off 0.1, 0.2 (then 0.4 to shutdown)
    assert robot.chain.gave_up


def test_a_fallback_may_set_its_own_window() -> None:
    """Fallback(verify_for=0.05): the restart is verified after 0.05 s, before the fault is back at 0.1 s."""
    fbs = ComponentFallbacks(on_component_fail=Fallback([restart, shutdown], max_retries=3, verify_for=0.05))
    robot = Robot(fbs, relapse=0.1, policy=RecoveryPolicy(max_episodes=1000))
    robot.run(0.0, 3.0)
    assert robot.finals()[0]["state"] == "recovered"
    assert "shutdown" not in robot.names()


def test_a_flapping_component_waits_longer_before_each_new_episode_and_the_streak_resets_when_stable() -> None:
    """Each restart holds through its window, then the fault returns: episodes k = 1, 2, 3... start
    their first attempt after 0, 1, 2, 4 s (episode_backoff); after stable_after the wait is gone."""
    policy = RecoveryPolicy(verify_for=0.5, stable_after=20.0, max_episodes=100)
    robot = Robot(SEED, relapse=1.0, policy=policy)
    robot.run(0.0, 20.0)
    starts = [t for t, _ in robot.ran]
    gaps = [b - a for a, b in itertools.pairwise(starts)]
    assert gaps[:4] == pytest.approx([1.0 + 1.0, 1.0 + 2.0, 1.0 + 4.0, 1.0 + 8.0], abs=3 * TICK)
    assert all(r["state"] == "recovered" for r in robot.finals())
    # healthy for stable_after: the next episode starts at once
    robot.relapse, robot.healthy_until = None, math.inf  # fixed: healthy from now on
    robot.run(20.0, 45.0)
    robot.healthy_until = 45.0
    n = len(robot.ran)
    robot.run(45.0, 46.0)
    assert robot.ran[n][0] == pytest.approx(45.0, abs=TICK)


def test_the_intensity_limit_gives_up_and_says_so_then_holds_until_stable() -> None:
    """max_episodes=3 in 60 s: the 4th episode gives up at once (on_giveup runs, once), the record says
    why, and nothing runs while the flapping goes on; healthy for stable_after lifts it."""
    policy = RecoveryPolicy(verify_for=0.2, episode_backoff=Backoff(1e-9, 1.0, 1e-9), stable_after=30.0,
                            max_episodes=3, episode_window=60.0)
    robot = Robot(attrs.evolve(SEED, on_giveup=page), relapse=0.5, policy=policy)
    robot.run(0.0, 30.0)
    assert robot.names() == ["restart"] * 3 + ["page"]
    final = robot.finals()[-1]
    assert final["state"] == "gave_up" and final["attempts"][0]["action"].endswith("page")
    assert "intensity limit: 4 episodes in 60 s (max_episodes 3)" in final["escalations"][0]
    assert robot.chain.gave_up
    robot.healthy_until = math.inf
    robot.run(30.0, 59.0)
    assert robot.chain.gave_up  # healthy 29 s < stable_after
    robot.run(59.0, 61.0)
    assert not robot.chain.gave_up
    robot.healthy_until = 61.0
    robot.run(61.0, 62.0)
    assert robot.names()[-1] == "restart"


def test_an_outside_restart_lifts_the_intensity_give_up_and_cancels_the_episode() -> None:
    """rearm() (an operator's lifecycle transition): the open record is closed as cancelled, the hold goes."""
    robot = Robot(SEED, relapse=0.1)
    robot.run(0.0, 0.15)
    assert robot.chain.record is not None and not robot.chain.record.closed
    robot.chain.rearm(0.2)
    assert robot.records[-1]["state"] == "cancelled" and robot.records[-1]["closed"]
    assert robot.chain.record is None and not robot.chain.gave_up


@pytest.mark.parametrize(("max_retries", "expected"), [(None, 1), (1, 1), (3, 3)])
def test_on_giveup_honours_its_max_retries(max_retries: int | None, expected: int) -> None:
    """A give-up action that fails is tried max_retries times (None: once), then the next one."""
    fbs = ComponentFallbacks(on_component_fail=Fallback(restart, max_retries=1),
                             on_giveup=Fallback([notify, page], max_retries=max_retries))
    robot = Robot(fbs, relapse=None, results={"restart": False, "notify": False, "page": True})
    robot.run(0.0, 30.0)
    assert robot.names() == ["restart"] + ["notify"] * expected + ["page"]
    assert robot.finals()[-1]["state"] == "gave_up"


def test_a_give_up_action_that_succeeds_is_not_retried() -> None:
    fbs = ComponentFallbacks(on_component_fail=Fallback(restart, max_retries=1),
                             on_giveup=Fallback([notify, page], max_retries=5))
    robot = Robot(fbs, relapse=None, results={"restart": False})
    robot.run(0.0, 30.0)
    assert robot.names() == ["restart", "notify", "page"]


def test_a_failure_level_that_flaps_still_spends_its_retries() -> None:
    """Algorithm- and component-level failures in turn: each level keeps its place in the episode,
    so the chain still ends (it restarted each level's fallback from its top before)."""
    fbs = ComponentFallbacks(on_algorithm_fail=Fallback(named("reset"), max_retries=2),
                             on_component_fail=Fallback(restart, max_retries=2), on_giveup=notify)
    chain = FallbackChain(fbs, Backoff(1e-9, 1.0, 1e-9), RecoveryPolicy(verify_for=0.5))
    ran, now = [], 0.0
    for i in range(400):
        action = chain.due(ALG if i % 2 else COMP, now)
        if action is not None:
            ran.append(action.name.split(":")[-1])
            chain.done(True, now)
        now += TICK
    assert ran == ["restart", "restart", "notify"]  # the algorithm level never got its turn: both ended


@pytest.mark.parametrize(("build", "fragment"), [
    (lambda: RecoveryPolicy(verify_for=-1), "verify_for must be a finite number >= 0"),
    (lambda: RecoveryPolicy(verify_for=math.nan), "verify_for must be a finite number >= 0"),
    (lambda: RecoveryPolicy(verify_for=math.inf), "verify_for"),
    (lambda: RecoveryPolicy(stable_after=0), "stable_after must be a finite number > 0"),
    (lambda: RecoveryPolicy(episode_window=-5), "episode_window must be a finite number > 0"),
    (lambda: RecoveryPolicy(max_episodes=0), "max_episodes must be an int >= 1"),
    (lambda: RecoveryPolicy(max_episodes=True), "max_episodes must be an int >= 1"),
    (lambda: RecoveryPolicy(episode_backoff={"initial": math.nan}), "initial must be a finite number"),
    (lambda: RecoveryPolicy(episode_backoff=3), "recovery.episode_backoff must be a Backoff"),
    (lambda: BaseComponentConfig.from_dict({"recovery": {"verify": 1}}), "recovery:.*verify"),
    (lambda: BaseComponentConfig(recovery="fast"), "recovery must be a RecoveryPolicy"),
    (lambda: Fallback(restart, verify_for=-0.1), "verify_for must be None"),
    (lambda: Fallback(restart, verify_for=math.inf), "verify_for must be None"),
])
def test_bad_recovery_config_is_refused_naming_the_field(build: object, fragment: str) -> None:
    with pytest.raises((InvalidConfig, InvalidAction), match=fragment):
        build()  # type: ignore[operator]


def test_recovery_config_and_fallback_window_round_trip_through_json() -> None:
    config = BaseComponentConfig(recovery=RecoveryPolicy(verify_for=1.5, max_episodes=2))
    assert BaseComponentConfig.from_dict(config.to_dict()) == config
    from ros_sugar import actions

    fallback = Fallback(actions.log(msg="x"), max_retries=2, verify_for=0.25)
    assert fallback.to_dict()["verify_for"] == 0.25
    legacy = {k: v for k, v in fallback.to_dict().items() if k != "verify_for"}  # JSON of before
    assert Fallback.from_dict(legacy).verify_for is None


def test_a_record_keeps_a_bounded_number_of_attempts() -> None:
    """An episode retried forever keeps its first and latest attempts, and counts the rest."""
    record = EpisodeRecord("worker", "fallbacks", 1, 2, "x" * 10_000, 0.0, 0.0)
    assert len(record.trigger) <= 300
    for i in range(1000):
        record.begin(f"a{i}", float(i))
        record.end("failed", float(i) + 0.5)
    data = record.to_dict()
    assert len(data["attempts"]) == 100 and data["dropped_attempts"] == 900
    assert data["attempts"][0]["action"] == "a0" and data["attempts"][-1]["action"] == "a999"


def test_a_self_restart_through_the_lifecycle_service_does_not_escape_the_intensity_limit() -> None:
    """A restart that reaches the component as an outside request cancels (rearms) the episode each
    time; the episodes are still counted: past max_episodes in the window it gives up (before, 120
    restarts a minute, each record 'cancelled')."""
    robot = Robot(SEED, relapse=0.5, policy=RecoveryPolicy(verify_for=3.0, max_episodes=5))
    now, ran = 0.0, 0
    while now < 60.0:
        action = robot.chain.due(robot.level(now), now)
        if action is not None:
            ran += 1
            robot.chain.rearm(now + 0.3)  # its late done() is discarded by the component's attempt id
            robot.healthy_until = now + 0.5
        now += TICK
    assert ran == 5 and robot.chain.gave_up
    assert robot.records[-1]["state"] == "gave_up" and "intensity limit" in robot.records[-1]["escalations"][0]


def test_a_closed_record_does_not_change_and_escalations_are_bounded() -> None:
    """Levels flapping after the give-up add nothing to the closed record (before: 3000 lines a minute)."""
    fbs = ComponentFallbacks(on_any_fail=Fallback(restart, max_retries=1),
                             on_algorithm_fail=Fallback(named("reset"), max_retries=1))
    chain = FallbackChain(fbs, Backoff(1e-9, 1.0, 1e-9), RecoveryPolicy())
    now = 0.0
    for i in range(3000):
        action = chain.due(ALG if i % 2 else COMP, now)
        if action is not None:
            chain.done(False, now)
        now += TICK
    assert chain.record is not None and chain.record.closed and len(chain.record.escalations) == 4


def test_healthy_for_stable_after_forgets_the_episodes_counted() -> None:
    """After the intensity give-up is lifted by a stable period, the next failure is an episode like any
    other, not a give-up at once."""
    policy = RecoveryPolicy(verify_for=0.2, episode_backoff=Backoff(1e-9, 1.0, 1e-9), stable_after=5.0,
                            max_episodes=2, episode_window=60.0)
    robot = Robot(attrs.evolve(SEED, on_giveup=page), relapse=0.3, policy=policy)
    robot.run(0.0, 3.0)
    assert robot.names()[-1] == "page" and robot.chain.gave_up
    robot.healthy_until = 9.0  # 6 s healthy > stable_after, then the fault again
    robot.run(3.0, 9.1)
    assert not robot.chain.gave_up
    robot.run(9.1, 9.5)
    assert robot.names()[-1] == "restart"


def test_an_intensity_give_up_healthy_before_its_give_up_actions_end_is_closed_gave_up() -> None:
    """Held by the limit, healthy through the window while a give-up action keeps failing: the record
    closes as gave_up, not recovered, and the hold stays."""
    fbs = ComponentFallbacks(on_component_fail=Fallback(restart, max_retries=None),
                             on_giveup=Fallback(page, max_retries=50))
    policy = RecoveryPolicy(verify_for=0.0, episode_backoff=Backoff(1e-9, 1.0, 1e-9), max_episodes=1)
    robot = Robot(fbs, relapse=0.1, policy=policy, results={"page": False})
    robot.run(0.0, 0.5)
    assert robot.chain.gave_up and robot.names()[-1] == "page"
    robot.healthy_until = math.inf
    robot.run(0.5, 10.0)
    assert robot.records[-1]["state"] == "gave_up" and robot.records[-1]["closed"]
    assert robot.chain.gave_up  # held until stable_after


def test_healthy_but_not_active_fails_a_verification() -> None:
    """The pure chain's own rule: healthy means HEALTHY and ACTIVE."""
    chain = FallbackChain(SEED, Backoff(1e-9, 1.0, 1e-9), RecoveryPolicy(verify_for=1.0))
    assert chain.due(COMP, 0.0) is not None
    chain.done(True, 0.0)
    for i in range(1, 100):
        chain.due(OK, i * TICK, can_act=False)
    assert chain.record is not None and chain.record.state != "recovered"
