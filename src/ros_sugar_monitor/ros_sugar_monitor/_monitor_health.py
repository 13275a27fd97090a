"""`MonitorHealth`: the Monitor's side of component health, its own heartbeat and ``/diagnostics``.

Each component's ``<name>/status`` goes to the `HealthWatch` (only the instance the Launcher announced
counts; another recipe's instance is ignored with one ERROR line); a verdict of silent or failed past
the `RestartPolicy`'s windows is a restart (a lifecycle restart on the restart runner, then a respawn
request to the Launcher), one `HealthEpisodes` episode on ``sugar/recoveries``. A component of another
host that goes silent is UNREACHABLE (`Partitions`), never restarted. A health callback much later than
the last means the Monitor itself was not running (frozen): what the watch saw is discarded. Once a
second, ``/diagnostics`` gets one status per component, one for the Monitor (its counts, its lag) and
the recorder's; at `HEARTBEAT_RATE` the Monitor's own ``ComponentStatus``.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from ros_sugar import actions as builtins
from ros_sugar.actions import RESPAWN_TOPIC
from ros_sugar.core import ActionContext, EventDispatcher
from ros_sugar.core.action_runner import ActionRunner, Job, RunnerFull, Status
from ros_sugar.core.recipe_id import of_recipe
from ros_sugar.core.recovery_record import EpisodeRecord
from ros_sugar.core.ros_clock import RecipeClock
from ros_sugar.errors import InvalidState

from ._backpressure import DropTally
from ._log import HotLogger
from ._trace_values import values_json
from ._wake_timer import WakeTimer
from .health import Health, HealthWatch, Restart, RestartKind, RestartPolicy, Verdict
from .health_episodes import HealthEpisodes
from .monitor_topics import LAG_WARN
from .partition import PARTITION_EVENT, Change, Partitions
from .recording import Recorder
from .recovery_tally import RecoveryTally

__all__ = ["MonitorHealth", "diagnostics_label", "key_values"]


class MonitorHealth(Node):
    """The health part of `Monitor` (see the module docstring); its state is made by `Monitor.init_node`."""

    monitor_name: str
    sugar_recipe_id: str
    instance_id: str
    actions_run: int
    action_failures: int
    action_context: ActionContext
    frozen_for: list[float]
    _alive: bool
    _components: dict[str, float]
    _instances: dict[str, Any]
    _counts_lock: threading.Lock
    _publish_lock: threading.Lock
    _health_lock: threading.Lock
    _diagnostics_pub: Any
    _recoveries_pub: Any
    _status_pub: Any
    _trace_pub: Any
    _dispatcher: EventDispatcher
    _dropped_told: int
    _drops: DropTally
    _episodes: HealthEpisodes
    _evaluation_s: float
    _freeze_after: float
    _health: HealthWatch
    _health_wake: WakeTimer
    _hot_log: HotLogger
    _ignored: set[tuple[str, str]]
    _strangers: set[tuple[str, str]]
    _label: Callable[[str], str]
    _last_ran: float
    _levels: dict[str, int]
    _partitions: Partitions
    _policy: RestartPolicy
    _recipe_clock: RecipeClock
    _recorder: Recorder | None
    _restart_context: ActionContext
    _restart_runner: ActionRunner
    _runner: ActionRunner
    _tally: RecoveryTally

    def _ran(self) -> float:
        """Now, for a health callback (under the health lock): a callback later than the last by more than
        the smallest heartbeat_timeout means the Monitor was not running; what the watch saw is stale."""
        now = time.monotonic()
        gap, self._last_ran = now - self._last_ran, now
        if gap > self._freeze_after:
            self._health.resumed(now)
            self.frozen_for.append(gap)
            self.get_logger().warning(f"monitor was not running for {gap:.1f} s (frozen?): verdicts discarded, "
                                      "every component gets its start grace again")
        return now

    def _of_this_recipe(self, name: str, instance: str, what: str) -> bool:
        """Whether process `instance` of component `name` is this recipe's (a local component: that very
        instance; else one a Launcher of this recipe started); if not, one ERROR line per instance."""
        if not instance:
            return True  # a publisher that does not say: counts (HealthWatch)
        local = self._instances.get(name)
        own = (instance == getattr(local, "instance_id", instance) if local is not None
               else of_recipe(instance, self.sugar_recipe_id))
        if not own and (name, instance) not in self._strangers:
            self._strangers.add((name, instance))
            where = self.get_namespace()
            self.get_logger().error(
                f"component '{name}': {what} of process instance '{instance}', which is not of this recipe: another "
                f"recipe with the same names runs in namespace '{where}' on this domain; ignored here, but service "
                f"calls to '{where.rstrip('/')}/{name}' reach both recipes' nodes: give each recipe a namespace of "
                "its own")
        return own

    def _on_status_of(self, name: str) -> Callable[[Any], None]:
        def on_status(msg: Any) -> None:
            instance = str(msg.instance_id)
            if not self._of_this_recipe(name, instance, "a status"):
                return
            with self._health_lock:
                now = self._ran()
                counted = self._health.heard(name, msg.status, msg.msg, now, instance, str(msg.lifecycle_state))
                expected = self._health.expected_instance(name)
                if counted and msg.status:
                    self._levels[name] = int(msg.status)
            if not counted and (name, instance) not in self._ignored:
                self._ignored.add((name, instance))
                self.get_logger().warning(f"component '{name}': status of instance '{instance}' ignored: "
                                          f"the instance expected is '{expected}'")
            self._check_health()

        return on_status

    def _on_started(self, msg: Any) -> None:
        name, _, instance = str(msg.data).strip().partition(" ")
        instance = instance.strip()
        if name not in self._components or name in self._instances:
            return  # a local component is announced by no one
        if not self._of_this_recipe(name, instance, "a sugar/started announcement"):
            return
        with self._health_lock:
            self._health.started(name, self._ran(), instance)
        self.get_logger().info(f"component '{name}': a new process, started by the Launcher"
                               + (f" (instance '{instance}')" if instance else ""))
        self._check_health()

    def _check_health(self) -> None:
        records: list[EpisodeRecord] = []
        with self._health_lock:
            now = self._ran()
            due = self._health.due_restarts(now)
            wake = self._health.wake_at(now)
            wall = time.time()
            for restart in due:
                records.append(self._episodes.restarted(
                    restart, level=self._levels.get(restart.component, 0),
                    instance=self._health.expected_instance(restart.component), now=now, wall=wall))
            verdicts = self._health.verdicts(now)
            for verdict in verdicts:
                ended = self._episodes.observe(verdict, now)
                if ended is not None:
                    records.append(ended)
            changes = self._partitions.observe(verdicts, now, wall)
        self._partition_changed(changes)
        for record in records:
            self._publish_record(record)
        for restart in due:
            self._restart(restart)
        self._health_wake.at(wake)

    def _partition_changed(self, changes: list[Change]) -> None:
        """A component of another host unreachable, or heard again: a log line, its episode record, a trace."""
        from ros_sugar_msgs.msg import EventTrace

        for change in changes:
            if change.reachable:  # (rclpy: one call site, one severity)
                self.get_logger().info(change.line)
            else:
                self.get_logger().error(change.line)
            self._publish_record(change.record)
            trace = EventTrace(event_name=PARTITION_EVENT, event_id=PARTITION_EVENT, action_name=change.component,
                               success=change.reachable, outcome=change.line, values_json=values_json(
                                   {"host": change.host, "reachable": change.reachable}))
            with self._publish_lock:
                if self._alive and self.context.ok():
                    trace.header.stamp = trace.trigger_stamp = self.get_clock().now().to_msg()
                    self._trace_pub.publish(trace)

    def _publish_record(self, record: EpisodeRecord) -> None:
        msg = record.to_msg()
        with self._publish_lock:
            if self._alive and self.context.ok():
                msg.header.stamp = self.get_clock().now().to_msg()
                self._recoveries_pub.publish(msg)

    def _on_recovery(self, msg: Any) -> None:
        now = time.monotonic()
        with self._health_lock:
            self._tally.heard(msg, now)
        if self._recorder is not None:
            self._recorder.message(self._recoveries_pub.topic_name, msg, now)

    def _on_heartbeat_tick(self) -> None:
        from ros_sugar_msgs.msg import ComponentStatus

        with self._health_lock:
            self._ran()
        hung = self._runner.hung + self._restart_runner.hung
        msg = ComponentStatus(status=ComponentStatus.STATUS_FAILURE_COMPONENT_LEVEL if hung else
                              ComponentStatus.STATUS_HEALTHY, msg=f"{hung} action(s) hung" if hung else "",
                              instance_id=self.instance_id)
        with self._publish_lock:
            if self._alive and self.context.ok():
                msg.header.stamp = self.get_clock().now().to_msg()
                self._status_pub.publish(msg)

    def _restart(self, restart: Restart) -> None:
        name = restart.component
        self.get_logger().warning(f"component '{name}': {restart.kind.value} restart {restart.attempt} "
                                  f"({restart.reason})")
        if restart.kind is RestartKind.RESPAWN:
            try:
                heard = builtins.request_launcher(self.action_context, RESPAWN_TOPIC, name)
            except InvalidState as exc:
                self.get_logger().error(f"component '{name}': respawn not asked: {exc}")
                heard = False
            self._restart_done(restart, heard)
            return
        local = self._instances.get(name)
        run: Callable[[], Any] = ((lambda: local.drive_lifecycle("restart")) if local is not None else
                                  (lambda: builtins.restart(component=name).execute(self._restart_context)))
        try:
            job = self._restart_runner.submit(run, label=f"restart {name}", timeout=self._policy.lifecycle_deadline)
        except RunnerFull as exc:
            self.get_logger().error(f"component '{name}': lifecycle restart not run: {exc}")
            self._restart_done(restart, False)
            return
        job.add_done_callback(lambda done: self._lifecycle_restart_done(restart, done))

    def _lifecycle_restart_done(self, restart: Restart, job: Job) -> None:
        if job.status is Status.CANCELLED:
            return
        ok = job.status is Status.SUCCEEDED and job.value is True
        log = self.get_logger().info if ok else self.get_logger().error
        outcome = " ".join(job.describe().split())
        log(f"component '{restart.component}': lifecycle restart {outcome}")
        self._restart_done(restart, ok, "" if ok else outcome)

    def _restart_done(self, restart: Restart, success: bool, detail: str = "") -> None:
        with self._health_lock:
            now = time.monotonic()
            self._health.restart_done(restart, success, now)
            record = self._episodes.done(restart, success, now, detail)
        if record is not None:
            self._publish_record(record)

    def verdicts(self) -> list[Verdict]:
        """The health of every watched component now."""
        with self._health_lock:
            return self._health.verdicts(time.monotonic())

    # --- diagnostics -----------------------------------------------------------------------------------------
    def _on_diagnostics_tick(self) -> None:
        self._check_health()
        from diagnostic_msgs.msg import DiagnosticArray

        now = time.monotonic()
        with self._health_lock:
            verdicts = self._health.verdicts(now)
            for v in verdicts:
                if v.health is Health.ALIVE and v.age is not None:
                    self._tally.healthy(v.component, now - v.age)
            tallies = {v.component: self._tally.of(v.component) for v in verdicts}
        array = DiagnosticArray(status=[*(component_status(v, tallies[v.component], self._label(v.component))
                                          for v in verdicts),
                                        self._own_status()])
        if self._recorder is not None:
            array.status.append(self._recorder.diagnostic_status(self.monitor_name))
        array.status.append(self._recipe_clock.diagnostic_status(self._label(self.monitor_name)))
        with self._publish_lock:
            if self._alive and self.context.ok():
                array.header.stamp = self.get_clock().now().to_msg()
                self._diagnostics_pub.publish(array)

    def _own_status(self) -> Any:
        from diagnostic_msgs.msg import DiagnosticStatus

        d = self._dispatcher
        now = time.monotonic()
        with self._counts_lock:
            run, failed = self.actions_run, self.action_failures
            dropped, owed = self._drops.total, self._drops.pending(now)
        for line in owed:
            self._hot_log.error(line)
        hung, lag = self._runner.hung, self._runner.oldest_wait(now)
        newly_dropped = dropped > self._dropped_told
        self._dropped_told = dropped
        level = DiagnosticStatus.WARN if hung or newly_dropped or lag >= LAG_WARN else DiagnosticStatus.OK
        message = f"{len(d.events)} events, {d.firings} firings, {failed} of {run} actions failed"
        if dropped:
            message += f", {dropped} dropped (action queue full)"
        if lag >= LAG_WARN:
            message += f"; lagging: the oldest queued action has waited {lag:.1f} s"
        cost = f"{self._evaluation_s / d.messages * 1e6:.1f}" if d.messages else ""
        label = self._label(self.monitor_name)
        return DiagnosticStatus(level=level, name=f"sugar/{label}", hardware_id=label,
                                message=message, values=key_values(
                                    events=len(d.events), topics=len(d.topics), messages=d.messages,
                                    evaluations=d.evaluations, evaluation_us_per_message=cost,
                                    firings=d.firings, actions_run=run,
                                    action_failures=failed, actions_hung=hung, actions_queued=self._runner.queued,
                                    actions_dropped=dropped, oldest_queued_s=f"{lag:.3f}",
                                    actions_unreachable=self._partitions.refused_total))


_LEVELS = {Health.ALIVE: "OK", Health.STARTING: "OK", Health.STOPPED: "OK", Health.FAILED: "WARN",
           Health.INACTIVE: "WARN", Health.SILENT: "STALE", Health.NEVER_HEARD: "STALE", Health.UNREACHABLE: "STALE"}


def diagnostics_label(namespace: str, name: str) -> str:
    """`name` of a node in `namespace` (no slashes at the ends) as diagnostics name it: ``robot1/worker``."""
    return f"{namespace}/{name}" if namespace else name


def component_status(verdict: Verdict, tally: Any, label: str) -> Any:
    """A component's DiagnosticStatus: ERROR when the watch gave up, or its latest recovery record is a
    give-up (any source); else the level of its verdict."""
    from diagnostic_msgs.msg import DiagnosticStatus

    given_up = verdict.gave_up or tally.given_up
    level = DiagnosticStatus.ERROR if given_up else getattr(DiagnosticStatus, _LEVELS[verdict.health])
    age = "" if verdict.age is None else f"{verdict.age:.3f}"
    message = f"{verdict.health.name}: {verdict.detail}"
    if tally.given_up:
        message += f"; {tally.given_up_detail}"
    elif verdict.gave_up:
        message += "; given up by the monitor"
    return DiagnosticStatus(level=level, name=f"sugar/{label}", hardware_id=label,
                            message=message, values=key_values(
                                health=verdict.health.name, status_level=verdict.level.name,
                                lifecycle=verdict.lifecycle,
                                heartbeat_age_s=age, restarts=verdict.restarts, attempts=verdict.attempts,
                                gave_up=verdict.gave_up, recoveries=tally.recoveries,
                                recoveries_gave_up=tally.gave_up, last_recovery=tally.last,
                                last_recovery_source=tally.last_source))



def key_values(**values: Any) -> list[Any]:
    from diagnostic_msgs.msg import KeyValue

    return [KeyValue(key=k, value=str(v)) for k, v in values.items()]
