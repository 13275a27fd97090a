"""`MultiHostRun`: a `ProcessRun` whose recipe has components on other hosts (``add_pkg(host=NAME)``).

The local processes run as in `ProcessRun`, unchanged. For each other host:

- `start()` first waits for its agent (``sugar host --name NAME``, `ros_sugar_monitor.host_agent`) to
  answer a status request, all hosts at once, within ``host_timeout``; one that does not is refused
  with the host named (`LaunchError`), before any process starts anywhere.
- Each of its components is started by a ``start`` request carrying the component's parameters
  (the same `recipe_params` a local process gets), the package and executable to run, and the
  recipe's `RespawnPolicy`, then brought to ACTIVE over ``lifecycle_msgs`` from here, beside the
  local bring-ups.
- A crash is the agent's to respawn (it brings the new process back up itself); a respawn asked of
  the Launcher (the Monitor's health policy, a ``respawn`` action) is forwarded to the agent, unless
  the host is lost: nothing is started anywhere for a component that cannot be told dead from
  unreachable.
- The agent's status topic is its heartbeat (`HostWatch`): silent past ``host_timeout``, the host is
  reported lost (dead or unreachable: it cannot tell); heard again, back (a restarted agent, with
  none of its components, is said so).
- `stop()` shuts the components down over their lifecycle, asks each agent to stop the recipe's
  processes and waits until its status shows none of them.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import functools
import json
import logging
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

import attrs
from rclpy.node import Node
from std_msgs.msg import String

from ros_sugar.core.lifecycle_client import LifecycleClient
from ros_sugar.core.service_call import call_once, call_until_answered
from ros_sugar_msgs.srv import HostRequest

from .host_agent import STATUS_QOS, STOP_TIMEOUT
from .host_requests import request_service, status_topic
from .recipe import Package
from .recipe_params import RecipeParams, node_key
from .run_common import LaunchError
from .run_processes import ProcessRun

__all__ = ["HostWatch", "MultiHostRun"]

_log = logging.getLogger("ros_sugar_monitor.launcher")
_CHECK_PERIOD = 0.2  # seconds between looks at the agents' silence
_REQUEST_TIMEOUT = 5.0  # seconds an agent has to answer a start, stop or respawn request


class HostWatch:
    """Which agents are heard, and which are lost (silent past `timeout`). Pure: time passed in."""

    def __init__(self, hosts: Iterable[str], timeout: float) -> None:
        self.timeout = timeout
        self._heard: dict[str, float | None] = {h: None for h in hosts}
        self._boot: dict[str, str] = {}
        self.lost: set[str] = set()
        self.lost_at: dict[str, float] = {}

    def heard(self, host: str, boot: str, now: float) -> list[str]:
        """A status of `host`'s agent (run `boot`); lines to log (back, restarted)."""
        if host not in self._heard:
            return []
        lines = []
        if host in self.lost:
            self.lost.discard(host)
            lasted = now - self.lost_at.pop(host, now)
            lines.append(f"host '{host}' back after {lasted:.1f} s: its agent is heard again")
        known = self._boot.get(host)
        if known is not None and known != boot:
            lines.append(f"host '{host}': its agent restarted (run {known} -> {boot}): the components it ran there "
                         "are gone, and are not started again by this Launcher (stop and start the recipe)")
        self._boot[host] = boot
        self._heard[host] = now
        return lines

    def check(self, now: float) -> list[str]:
        """The hosts lost since the last check: heard once, then silent for `timeout` or longer."""
        newly = []
        for host, at in self._heard.items():
            if at is not None and host not in self.lost and now - at >= self.timeout:
                self.lost.add(host)
                self.lost_at[host] = at
                newly.append(host)
        return newly

    def silence(self, host: str, now: float) -> float:
        at = self._heard.get(host)
        return 0.0 if at is None else now - at


@attrs.define
class _Remote:
    name: str
    host: str
    package: Package
    lifecycle: LifecycleClient | None = None
    started: bool = False
    gave_up: bool = False


class MultiHostRun(ProcessRun):
    """See the module docstring."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.remotes = {c.component_name: _Remote(c.component_name, p.host, p)
                        for p in self.recipe.packages if p.host is not None for c in p.components}
        self.host_names = sorted({r.host for r in self.remotes.values()})
        self.host_watch = HostWatch(self.host_names, self.recipe.host_timeout)
        self.host_status: dict[str, dict[str, Any]] = {}
        self._clients: dict[str, Any] = {}
        self._host_lock = threading.Lock()
        self._stop_wait = threading.Condition(self._host_lock)

    # --- hooks of ProcessRun -----------------------------------------------------------------------
    def local_packages(self) -> list[Package]:
        return [p for p in self.recipe.packages if p.host is None]

    def start_launcher_node(self) -> Node:
        node = super().start_launcher_node()
        for host in self.host_names:
            self._clients[host] = node.create_client(HostRequest, request_service(host))
            node.create_subscription(String, status_topic(host), functools.partial(self._on_host_status, host),
                                     STATUS_QOS)
        node.create_timer(_CHECK_PERIOD, self._check_hosts)
        for remote in self.remotes.values():
            remote.lifecycle = LifecycleClient(node, node_key(remote.name, self.recipe.namespace), self.interrupted)
        return node

    def _start_processes(self, recipe: RecipeParams) -> None:
        self._wait_for_agents()
        super()._start_processes(recipe)

    def other_bring_ups(self) -> list[tuple[str, Callable[[], list[str]]]]:
        return [(r.name, functools.partial(self._remote_up, r)) for r in self.remotes.values()]

    def respawn_requested(self, name: str) -> None:
        remote = self.remotes.get(name)
        if remote is None:
            super().respawn_requested(name)
            return
        if remote.host in self.host_watch.lost:
            _log.warning("launcher: respawn of component '%s' requested: host '%s' is lost (dead or unreachable): "
                         "not forwarded, so that no second instance can start", name, remote.host)
            return
        worker = threading.Thread(target=self._forward_respawn, args=(remote,), name=f"sugar-respawn-{name}",
                                  daemon=True)
        self.keep_worker(worker)

    def wind_down_jobs(self) -> list[Callable[[float], None]]:
        def shut_down(remote: _Remote, deadline: float) -> None:
            assert remote.lifecycle is not None
            if not remote.lifecycle.shut_down(deadline):
                _log.warning("launcher: component '%s' (host '%s') did not shut down cleanly (lifecycle)", remote.name,
                             remote.host)

        return [*super().wind_down_jobs(),
                *(functools.partial(shut_down, r) for r in self.remotes.values()
                  if r.started and r.lifecycle is not None and r.host not in self.host_watch.lost)]

    def stop_mode(self) -> None:
        threads = [threading.Thread(target=self._stop_host, args=(h,), name=f"sugar-stop-{h}", daemon=True)
                   for h in self.host_names if any(r.started and r.host == h for r in self.remotes.values())]
        for t in threads:
            t.start()
        for t in threads:
            t.join(3 * STOP_TIMEOUT + _REQUEST_TIMEOUT)
        super().stop_mode()

    # --- the agents ----------------------------------------------------------------------------------
    def _request(self, host: str, op: str, **fields: Any) -> Any:
        return HostRequest.Request(op=op, recipe_id=self.recipe_id, node_namespace=self.recipe.namespace, **fields)

    def _wait_for_agents(self) -> None:
        timeout = self.recipe.host_timeout
        deadline = time.monotonic() + timeout
        answers: dict[str, Any] = {}

        def ask(host: str) -> None:
            answers[host] = call_until_answered(self._clients[host], self._request(host, HostRequest.Request.OP_STATUS),
                                                deadline, attempt=1.0, stop=self.interrupted)

        threads = [threading.Thread(target=ask, args=(h,), name=f"sugar-agent-{h}") for h in self.host_names]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if self.interrupted():
            return
        missing = [h for h in self.host_names if answers.get(h) is None]
        if missing:
            raise LaunchError([f"host '{h}' (component(s) {self._names_on(h)}): no agent answered within "
                               f"{timeout:g} s (service {request_service(h)}); run `ros2 run ros_sugar_monitor "
                               f"sugar host --name {h}` there, on this ROS_DOMAIN_ID"
                               for h in missing])
        for host in self.host_names:
            _log.info("launcher: host '%s': agent up (%s)", host, _brief(answers[host].detail_json))

    def _names_on(self, host: str) -> str:
        return ", ".join(r.name for r in self.remotes.values() if r.host == host)

    def _remote_up(self, remote: _Remote) -> list[str]:
        """Start `remote` through its agent, then bring it to ACTIVE (or INACTIVE) from here; [] or [why not]."""
        if self.interrupted():
            return []
        package = remote.package
        activate = remote.name in package.activate
        params = self.params.component(remote.name)
        request = self._request(
            remote.host, HostRequest.Request.OP_START, name=remote.name, package=package.package,
            executable=package.executable, log_level=package.log_level or "",
            params_json=json.dumps(dict(params.params)),
            policy_json=json.dumps(attrs.asdict(self.recipe.process_policy)), activate=activate,
            activation_timeout=self.recipe.activation_timeout)
        answer = call_once(self._clients[remote.host], request, time.monotonic() + _REQUEST_TIMEOUT,
                           stop=self.interrupted)
        what = f"component '{remote.name}' (host '{remote.host}')"
        if answer is None:
            return [] if self.interrupted() else [f"{what}: the agent did not answer its start within "
                                                  f"{_REQUEST_TIMEOUT:g} s"]
        if not answer.ok:
            return [f"{what}: the agent refused to start it: {answer.reason}"]
        remote.started = True
        assert remote.lifecycle is not None
        timeout = self.recipe.activation_timeout
        deadline = time.monotonic() + timeout
        target = "active" if activate else "inactive"
        if not remote.lifecycle.wait_ready(deadline):
            return [] if self.interrupted() else [f"{what} did not answer within {timeout:g} s"]
        if not remote.lifecycle.bring_to(target, deadline):
            return [] if self.interrupted() else [f"{what} did not become {target.upper()} within {timeout:g} s"]
        _log.info("launcher: component '%s' %s on host '%s' (%s)", remote.name, target, remote.host,
                  _brief(answer.detail_json))
        return []

    def _forward_respawn(self, remote: _Remote) -> None:
        answer = call_once(self._clients[remote.host], self._request(remote.host, HostRequest.Request.OP_RESPAWN,
                                                                     name=remote.name),
                           time.monotonic() + _REQUEST_TIMEOUT, stop=self.interrupted)
        if answer is None:
            _log.error("launcher: respawn of component '%s': host '%s' did not answer", remote.name, remote.host)
        elif not answer.ok:
            _log.error("launcher: respawn of component '%s': host '%s' refused: %s", remote.name, remote.host,
                       answer.reason)
        else:
            _log.warning("launcher: respawn of component '%s' asked of host '%s'", remote.name, remote.host)

    def _stop_host(self, host: str) -> None:
        if host in self.host_watch.lost:
            _log.error("launcher: host '%s' is lost: its components are not stopped from here (its agent stops "
                       "them when it is stopped)", host)
            return
        answer = call_once(self._clients[host], self._request(host, HostRequest.Request.OP_STOP),
                           time.monotonic() + _REQUEST_TIMEOUT)
        if answer is None or not answer.ok:
            _log.error("launcher: host '%s' did not stop the recipe's components: %s", host,
                       "no answer" if answer is None else answer.reason)
            return
        deadline = time.monotonic() + 3 * STOP_TIMEOUT
        with self._stop_wait:
            while self._remaining(host) and time.monotonic() < deadline:
                self._stop_wait.wait(max(0.0, deadline - time.monotonic()))
            left = self._remaining(host)
        if left:
            _log.error("launcher: host '%s' still runs %s", host, ", ".join(left))
        else:
            _log.info("launcher: host '%s': the recipe's components stopped", host)

    def _remaining(self, host: str) -> list[str]:
        """This recipe's components still supervised by `host`'s agent, by its latest status."""
        status = self.host_status.get(host, {})
        return [str(c.get("name")) for c in status.get("components", {}).values()
                if isinstance(c, dict) and c.get("recipe_id") == self.recipe_id]

    def _on_host_status(self, host: str, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        if not isinstance(status, dict):
            return
        now = time.monotonic()
        with self._stop_wait:
            self.host_status[host] = status
            lines = self.host_watch.heard(host, str(status.get("boot", "")), now)
            self._stop_wait.notify_all()
        for line in lines:
            _log.warning("launcher: %s", line)
        for comp in status.get("components", {}).values():
            remote = self.remotes.get(str(comp.get("name"))) if isinstance(comp, dict) else None
            if remote is not None and comp.get("recipe_id") == self.recipe_id and comp.get("state") == "gave_up" \
                    and not remote.gave_up:
                remote.gave_up = True
                _log.error("launcher: component '%s' (host '%s') crashed %s times in a row: its agent gave up "
                           "(on_process_fail max_retries=%s)", remote.name, host, comp.get("crashes"),
                           self.recipe.process_policy.max_retries)
                if self.recipe.giveup is not None:
                    self.workers.append(self.recipe.giveup.run(remote.name))

    def _check_hosts(self) -> None:
        now = time.monotonic()
        with self._host_lock:
            lost = self.host_watch.check(now)
        for host in lost:
            names = self._names_on(host)
            _log.error("launcher: host '%s' lost: its agent unheard for %.1f s (host_timeout %g s): dead or "
                       "unreachable; its components (%s) are not respawned from here", host,
                       self.host_watch.silence(host, now), self.recipe.host_timeout, names)


def _brief(detail: str) -> str:
    try:
        data = json.loads(detail)
    except ValueError:
        return detail[:80]
    if not isinstance(data, dict):
        return detail[:80]
    return ", ".join(f"{k} {v}" for k, v in data.items() if k in ("pid", "instance_id", "host"))
