"""(e) A persistent fault to the give-up: the seed's ``[restart, shutdown] x3`` fallback on a component
whose every step raises once broken (multi-process). The figure: from the `break_now` call to the
closed ``gave_up`` record on sugar/recoveries. The baseline, from the same run: what the chain is told
to wait (the back-offs before attempts 2-4) plus the attempts' own run time (each attempt's
``duration_s`` in that record) — so the ratio is what judging the attempts costs on top.
"""

from __future__ import annotations

import threading
import time

from _common import WAIT, Figure, Observer, children_logged, figure

SECTION = "e recovery"
BACKOFF = (0.1, 2.0, 5.0)  # the default fallback_backoff: initial, factor, max_delay
VERIFY_FOR = 1.0


def run() -> list[Figure]:
    from _broken import BreaksOnCue

    from ros_sugar.core import Action, ComponentFallbacks, Fallback
    from ros_sugar.core.config import Backoff, BaseComponentConfig, RecoveryPolicy
    from ros_sugar.core.recovery_record import RECOVERIES_TOPIC
    from ros_sugar.testing import wait_for
    from ros_sugar_monitor import Launcher
    from ros_sugar_msgs.msg import RecoveryEpisode

    backoff = Backoff(*BACKOFF)
    component = BreaksOnCue("broken", config=BaseComponentConfig(
        fallback_backoff=backoff, recovery=RecoveryPolicy(verify_for=VERIFY_FOR)))
    component.fallbacks = ComponentFallbacks(on_component_fail=Fallback(
        action=[Action(component.restart), Action(component.shutdown)], max_retries=3))
    launcher = Launcher(activation_timeout=WAIT)
    launcher.add_pkg(components=[component], multiprocessing=True)
    closed: list[tuple[float, RecoveryEpisode]] = []
    lock = threading.Lock()

    def on_record(msg: RecoveryEpisode) -> None:
        if msg.component == "broken" and msg.closed:
            with lock:
                closed.append((time.monotonic(), msg))

    with Observer("bench_persistent_fault") as obs, children_logged("persistent_fault"):
        obs.node.create_subscription(RecoveryEpisode, f"/{RECOVERIES_TOPIC}", on_record, 10)
        launcher.start()
        try:
            wait_for(lambda: obs.state("broken") == "active", WAIT, what="the component ACTIVE")
            broke = time.monotonic()
            assert obs.call("broken", "break_now") is True
            at, record = wait_for(lambda: closed[0] if closed else None, WAIT, what="the give-up record")
        finally:
            launcher.stop()
    took = at - broke
    actions = [a.action.rsplit(".", 1)[-1] for a in record.attempts]
    told = sum(backoff.delay(k) for k in range(1, len(record.attempts))) + sum(a.duration_s for a in record.attempts)
    print(f"  persistent fault -> give-up: {took:.2f} s, {record.state}, attempts {actions}; "
          f"back-offs + attempts' run time {told:.2f} s")
    assert record.state == "gave_up" and actions == ["restart"] * 3 + ["shutdown"], (record.state, actions)
    return [figure(SECTION, "persistent fault -> give-up ([restart, shutdown] x3) vs back-offs + attempts' run time",
                   took, told, "s", value_below=told + 1.0)]
