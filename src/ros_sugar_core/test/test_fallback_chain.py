"""FallbackChain on a fake clock: order, retry counts, give-up, re-arm, back-off, level changes."""

from __future__ import annotations

import pytest

from ros_sugar.core import Action, Backoff, ComponentFallbacks, Fallback, FallbackChain, StatusLevel
from ros_sugar.errors import InvalidAction

ALG = StatusLevel.FAILURE_ALGORITHM_LEVEL
COMP = StatusLevel.FAILURE_COMPONENT_LEVEL
SYS = StatusLevel.FAILURE_SYSTEM_LEVEL
GEN = StatusLevel.GENERAL_FAILURE
OK = StatusLevel.HEALTHY
NO_WAIT = Backoff(initial=1e-9, factor=1.0, max_delay=1e-9)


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
    """reset fails twice, restart succeeds; the next failure starts again from reset."""
    fbs = ComponentFallbacks(on_algorithm_fail=Fallback([reset, restart], max_retries=2))
    chain = FallbackChain(fbs, NO_WAIT)
    assert drive(chain, ALG, [False, False, True]) == ["reset", "reset", "restart"]
    assert chain.pending is None and not chain.gave_up and chain.failures == 0
    assert drive(chain, ALG, [False]) == ["reset"]


def test_healthy_rearms_even_after_giveup() -> None:
    """Becoming healthy by other means re-arms a chain that had given up."""
    chain = FallbackChain(ComponentFallbacks(on_any_fail=Fallback(reset, max_retries=1)), NO_WAIT)
    drive(chain, GEN, [False, False])
    assert chain.gave_up
    assert chain.due(OK, 100.0) is None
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
    (lambda: Fallback(reset, max_retries=2.5), "max_retries"),
    (lambda: Backoff(initial=0), "initial must be a number > 0"),
    (lambda: Backoff(factor=0.5), "factor must be >= 1"),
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
