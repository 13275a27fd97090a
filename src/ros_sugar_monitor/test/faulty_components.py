"""Components that misbehave on purpose, run by the `component` executable in child processes
(``-p component_class:=faulty_components:<Class>``, with this directory on PYTHONPATH)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn

from ros_sugar.core import Action, ComponentFallbacks, Fallback
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar.io.qos import QoSConfig
from ros_sugar.utils import component_action

_FOREVER = threading.Event()  # never set


class HangingStep(BaseComponent):
    """Its first step never returns."""

    def _execution_step(self) -> None:
        _FOREVER.wait()


class HangingFallback(BaseComponent):
    """Fails its algorithm at once; its only fallback never returns."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(Action(self.hang)))

    def _execution_step(self) -> None:
        self.health_status.set_fail_algorithm(algorithm_names=["scan_filter"])

    @component_action
    def hang(self) -> bool:
        _FOREVER.wait()
        return True


class BusyListener(HangingFallback):
    """Counts the messages of /fast while its steps take 0.3 s and its fallback hangs forever."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        if not kwargs.get("inputs"):
            kwargs["inputs"] = [Topic(name="/fast", msg_type="std_msgs/msg/Header", qos_profile=QoSConfig(depth=100),
                                      data_timeout=None)]
        super().__init__(name, **kwargs)
        self.received = 0

    def _cache_input(self, name: str) -> Callable[[Any], None]:
        store = super()._cache_input(name)

        def counting(msg: Any) -> None:
            self.received += 1
            store(msg)

        return counting

    def _execution_step(self) -> None:
        super()._execution_step()
        time.sleep(0.3)  # a long step, on the step thread

    @component_action
    def count(self) -> bool:
        return self.received  # type: ignore[return-value]

    @component_action
    def long_call(self) -> bool:
        time.sleep(2.0)
        return True


class SlowConfigure(BaseComponent):
    """on_configure takes 1.5 s (longer than the action_timeout and step_timeout the test sets)."""

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        time.sleep(1.5)
        return super().on_configure(state)


class Recovering(BaseComponent):
    """Fails its algorithm once, on its first step; `recover` (for fallbacks given as parameters) fixes it."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.failed = False

    def _execution_step(self) -> None:
        if not self.failed:
            self.failed = True
            self.health_status.set_fail_algorithm(algorithm_names=["scan_filter"])

    @component_action
    def recover(self) -> bool:
        return True


class FailsActivationOnceRespawned(BaseComponent):
    """Activates in its first process; every later process fails its activation (a device a killed process
    left busy, say). The file named by $SUGAR_TEST_MARKER says that a first process has run."""

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        import os

        marker = os.environ["SUGAR_TEST_MARKER"]
        if os.path.exists(marker):
            return TransitionCallbackReturn.FAILURE
        with open(marker, "w", encoding="utf-8") as f:
            f.write(str(os.getpid()))
        return super().on_activate(state)


class HangingConfigure(BaseComponent):
    """on_configure never returns."""

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        _FOREVER.wait()
        return super().on_configure(state)


class AlwaysBroken(BaseComponent):
    """Its step raises every time: a fault that no restart fixes."""

    def _execution_step(self) -> None:
        raise RuntimeError("encoder cable cut")


class FixedByRestart(BaseComponent):
    """Its step raises until its second activation: one restart fixes it."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.activations = 0

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.activations += 1
        return super().on_activate(state)

    def _execution_step(self) -> None:
        if self.activations < 2:
            raise RuntimeError("driver stuck until reset")


class ExitsInConfigure(BaseComponent):
    """Every process of it exits with 3 in on_configure (a crash loop that starts in the bring-up)."""

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        import os

        print("exits-in-configure: exiting with 3", flush=True)
        os._exit(3)


class DiesInSecondConfigure(BaseComponent):
    """Its second process exits with 4 in on_configure; the others come up. $SUGAR_TEST_MARKER, a file with one
    line per process that configured, counts them."""

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        import os

        marker = os.environ["SUGAR_TEST_MARKER"]
        with open(marker, "a+", encoding="utf-8") as f:
            f.seek(0)
            starts = len(f.read().splitlines()) + 1
            f.write(f"{os.getpid()}\n")
        if starts == 2:
            print("dies-in-second-configure: exiting with 4", flush=True)
            os._exit(4)
        return super().on_configure(state)
