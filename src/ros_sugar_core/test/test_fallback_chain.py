"""FallbackChain on a fake clock: order, retry counts, give-up, re-arm, back-off, level changes."""

from __future__ import annotations

import pytest

from ros_sugar.core import Action, Backoff, ComponentFallbacks, Fallback, FallbackChain, StatusLevel
from ros_sugar.core.config import RecoveryPolicy
from ros_sugar.errors import InvalidAction

ALG = StatusLevel.FAILURE_ALGORITHM_LEVEL
COMP = StatusLevel.FAILURE_COMPONENT_LEVEL
SYS = StatusLevel.FAILURE_SYSTEM_LEVEL
GEN = StatusLevel.GENERAL_FAILURE
OK = StatusLevel.HEALTHY
NO_WAIT = Backoff(initial=1e-9, factor=1.0, max_delay=1e-9)
AT_ONCE = RecoveryPolicy(verify_for=0, episode_backoff=NO_WAIT)  # Sugarcoat's rule: a True ends the episode


def named(name: str) -> Action:
    def act() -> bool:
        return False

    act.__qualname__ = name
    return Action(act)


reset, restart, shutdown, notify, alarm = (named(n) for n in ("reset", "restart", "shutdown", "notify", "alarm"))


def drive(chain: FallbackChain, level: StatusLevel, outcomes: list[bool], start: float = 0.0,
          step: float = 1.0) -> list[str]:
    """Tick once per `step`; each due action gets the next outcome. Returns the names run."""
    ran: list[str] = []
    now = start
    pending = list(outcomes)
    for _ in range(200):
        action = chain.due(level, now)
        if action is not None:
            ran.append(action.name.split(":")[-1])
            chain.done(pending.pop(0) if pending else False, now)
            if not pending and outcomes:
                break
        now += step
    return ran


def test_actions_run_in_order_each_up_to_max_retries_then_giveup_once() -> None:
    """[reset, restart] x3 each, then on_giveup's actions once each, then nothing."""
    fbs = ComponentFallbacks(on_algorithm_fail=Fallback([reset, restart], max_retries=3),
                             on_giveup=Fallback([notify, alarm]))
    chain = FallbackChain(fbs, NO_WAIT)
    ran = drive(chain, ALG, [False] * 20)
    assert ran == ["reset"] * 3 + ["restart"] * 3 + ["notify", "alarm"]
    assert chain.gave_up
    assert chain.due(ALG, 1e6) is None


def test_no_giveup_fallback_gives_up_silently() -> None:
    """Without on_giveup, the chain just stops after the last action."""
    chain = FallbackChain(ComponentFallbacks(on_component_fail=Fallback(restart, max_retries=2)), NO_WAIT)
    assert drive(chain, COMP, [False] * 5) == ["restart", "restart"]
    assert chain.gave_up


def test_max_retries_none_retries_the_first_action_forever() -> None:
    """max_retries=None: later actions are never reached."""
    chain = FallbackChain(ComponentFallbacks(on_any_fail=Fallback([reset, restart])), NO_WAIT)
    assert set(drive(chain, GEN, [False] * 50)) == {"reset"}
    assert not chain.gave_up


def test_specific_level_first_then_on_any_fail() -> None:
    """A level with its own fallback uses it; other levels and general failures use on_any_fail."""
    fbs = ComponentFallbacks(on_any_fail=Fallback(notify, max_retries=1),
                             on_system_fail=Fallback(restart, max_retries=1))
    assert drive(FallbackChain(fbs, NO_WAIT), SYS, [False]) == ["restart"]
    assert drive(FallbackChain(fbs, NO_WAIT), ALG, [False]) == ["notify"]
    assert drive(FallbackChain(fbs, NO_WAIT), GEN, [False]) == ["notify"]


def test_success_rearms_the_chain_for_the_next_episode() -> None:
    """reset fails twice, restart succeeds (nothing to verify); the next failure starts again from reset."""
    fbs = ComponentFallbacks(on_algorithm_fail=Fallback([reset, restart], max_retries=2))
    chain = FallbackChain(fbs, NO_WAIT, AT_ONCE)
    assert drive(chain, ALG, [False, False, True]) == ["reset", "reset", "restart"]
    assert chain.pending is None and not chain.gave_up and chain.failures == 0
    assert drive(chain, ALG, [False]) == ["reset"]


def test_healthy_rearms_even_after_giveup() -> None:
    """Becoming healthy by other means, for the verification window, re-arms a chain that had given up."""
    chain = FallbackChain(ComponentFallbacks(on_any_fail=Fallback(reset, max_retries=1)), NO_WAIT)
    drive(chain, GEN, [False, False])
    assert chain.gave_up
    assert chain.due(OK, 100.0) is None
    assert chain.due(OK, 102.9) is None and chain.gave_up  # a healthy blip is no recovery
    assert chain.due(OK, 103.0) is None
    assert not chain.gave_up
    assert drive(chain, GEN, [False]) == ["reset"]


def test_back_off_spaces_retries_exponentially_and_caps() -> None:
    """With initial=1, factor=2, max=5: retries at t=0, 1, 3, 7, 12, 17 (ticks every 0.5 s)."""
    chain = FallbackChain(ComponentFallbacks(on_any_fail=Fallback(reset)), Backoff(initial=1.0, factor=2.0,
                                                                                   max_delay=5.0))
    times = []
    now = 0.0
    while now <= 18.0:
        if chain.due(GEN, now) is not None:
            times.append(now)
            chain.done(False, now)
        now += 0.5
    assert times == [0.0, 1.0, 3.0, 7.0, 12.0, 17.0]


def test_nothing_is_due_while_an_action_is_out() -> None:
    """A second tick before done() returns None; done() without an action out is an error."""
    chain = FallbackChain(ComponentFallbacks(on_any_fail=Fallback(reset)), NO_WAIT)
    assert chain.due(GEN, 0.0) is reset
    assert chain.due(GEN, 1.0) is None
    chain.done(False, 1.0)
    with pytest.raises(RuntimeError, match="without an action out"):
        chain.done(False, 2.0)


def test_level_change_starts_that_levels_fallback() -> None:
    """Algorithm failure escalating to a component failure switches to on_component_fail from its top."""
    fbs = ComponentFallbacks(on_algorithm_fail=Fallback(reset, max_retries=5),
                             on_component_fail=Fallback([restart, shutdown], max_retries=1))
    chain = FallbackChain(fbs, NO_WAIT)
    assert drive(chain, ALG, [False, False]) == ["reset", "reset"]
    assert drive(chain, COMP, [False, False]) == ["restart", "shutdown"]


def test_backoff_delay_values() -> None:
    """Backoff.delay: none before the first failure, then initial * factor**k, capped."""
    b = Backoff(initial=0.1, factor=3.0, max_delay=1.0)
    assert [b.delay(k) for k in range(5)] == [0.0, 0.1, pytest.approx(0.3), pytest.approx(0.9), 1.0]
    assert b.delay(10_000) == 1.0


@pytest.mark.parametrize(("build", "fragment"), [
    (lambda: Fallback([]), "at least one Action"),
    (lambda: Fallback("restart"), "takes Actions"),
    (lambda: Fallback(reset, max_retries=0), "max_retries must be an int >= 1"),
    (lambda: Fallback(reset, max_retries=2.5), "max_retries"),  # type: ignore[arg-type]
    (lambda: Backoff(initial=0), "initial must be a finite number > 0"),
    (lambda: Backoff(factor=0.5), "factor must be a finite number >= 1"),
])
def test_bad_fallbacks_are_named(build: object, fragment: str) -> None:
    """Invalid fallback definitions fail at construction with what was expected."""
    with pytest.raises((InvalidAction, ValueError), match=fragment):
        build()  # type: ignore[operator]


def test_component_fallbacks_accept_bare_actions() -> None:
    """An Action (or list) given for a level becomes Fallback(action), retried forever."""
    fbs = ComponentFallbacks(on_component_fail=restart, on_giveup=[notify, alarm])
    assert fbs.on_component_fail == Fallback(restart)
    assert fbs.on_giveup is not None and fbs.on_giveup.action == (notify, alarm)


def test_a_level_change_keeps_the_back_off_already_due() -> None:
    """A failed attempt at one level, then a level change: the other level's action waits out the back-off."""
    fbs = ComponentFallbacks(on_algorithm_fail=Fallback(reset), on_component_fail=Fallback(restart))
    chain = FallbackChain(fbs, Backoff(initial=2.0, factor=1.0, max_delay=2.0))
    assert chain.due(ALG, 0.0) is reset
    chain.done(False, 0.0)
    assert chain.due(COMP, 0.5) is None  # not at tick rate: the back-off carries over the level change
    assert chain.due(COMP, 1.9) is None
    assert chain.due(COMP, 2.0) is restart


def test_component_fallbacks_are_immutable_and_shareable() -> None:
    """ComponentFallbacks is frozen; defaults come through attrs.evolve, leaving the original alone."""
    import attrs

    fbs = ComponentFallbacks(on_component_fail=restart)
    with pytest.raises(attrs.exceptions.FrozenInstanceError):
        fbs.on_any_fail = Fallback(reset)  # type: ignore[misc]
    filled = attrs.evolve(fbs, on_any_fail=reset)
    assert fbs.on_any_fail is None and filled.on_any_fail == Fallback(reset)
    assert filled.on_component_fail is fbs.on_component_fail


def test_two_components_sharing_fallbacks_each_broadcast_their_own_status() -> None:
    """The default on_any_fail is written into a copy: each component broadcasts itself (defect 8)."""
    from ros_sugar.core.base_component import BaseComponent

    shared = ComponentFallbacks(on_component_fail=restart)
    first, second = BaseComponent("first", fallbacks=shared), BaseComponent("second", fallbacks=shared)
    assert shared.on_any_fail is None
    for component in (first, second):
        default = component.fallbacks.on_any_fail
        assert default is not None and default.action[0].method.__self__ is component  # type: ignore[union-attr]


def test_fallback_json_carries_a_schema_header() -> None:
    """Fallback and ComponentFallbacks JSON have schema/version like every Sugar object; others are refused."""
    from ros_sugar import actions
    from ros_sugar.errors import SerializationError

    fallback = Fallback(actions.log(msg="x"), max_retries=2)
    data = fallback.to_dict()
    assert (data["schema"], data["version"]) == ("ros_sugar/fallback", 1)
    assert Fallback.from_dict(data).to_dict() == data
    fbs = ComponentFallbacks(on_giveup=fallback).to_dict()
    assert (fbs["schema"], fbs["version"]) == ("ros_sugar/fallbacks", 1)
    for bad, fragment in (({**data, "version": 2}, "fallback.version: this Sugar reads version 1"),
                          ({k: v for k, v in data.items() if k != "schema"}, "fallback: missing field 'schema'"),
                          ({**data, "schema": "ros_sugar/fallbacks"}, "expected 'ros_sugar/fallback'")):
        with pytest.raises(SerializationError, match=fragment):
            Fallback.from_dict(bad)
    with pytest.raises(SerializationError, match=r"fallbacks\.version"):
        ComponentFallbacks.from_dict({**fbs, "version": 7})


def test_a_healthy_report_while_an_action_is_out_does_not_start_a_second_one() -> None:
    """Health flapping to HEALTHY and back while an action runs: nothing more is due until it is done."""
    chain = FallbackChain(ComponentFallbacks(on_any_fail=Fallback(reset)), NO_WAIT)
    assert chain.due(GEN, 0.0) is reset
    assert chain.due(OK, 0.1) is None
    assert chain.due(GEN, 0.2) is None  # the first action is still out
    chain.done(True, 0.3)
    assert chain.due(GEN, 0.4) is None  # failed inside its verification window: a retry, after the back-off
    assert chain.due(GEN, 0.5) is reset
