"""What a host agent accepts (`ros_sugar_monitor.host_agent`), checked before anything runs. Pure: no rclpy.

Names (a host, a node, a package, an executable, a namespace), the component parameters of a start
request (`MAX_PARAMS_CHARS`, the component executable's parameter names, each a string of JSON), its
respawn policy, and the rate of requests (`TokenBucket`). A refusal is a `RequestRefused` whose text is
the reason the agent sends back.
"""

from __future__ import annotations

import json
import re
from typing import Any

import attrs

from ros_sugar.core.config import Backoff
from ros_sugar.errors import SugarError

from .processes import RespawnPolicy

__all__ = ["MAX_COMPONENTS", "MAX_PARAMS_CHARS", "RequestRefused", "StartRequest", "TokenBucket", "agent_node",
           "check_host_name", "checked_name", "checked_start", "request_service", "status_topic"]

MAX_PARAMS_CHARS = 256 * 1024  # one request's params_json
MAX_COMPONENTS = 64  # processes one agent supervises
RATE_PER_SECOND, RATE_BURST = 20.0, 40  # requests served; beyond: refused "too many requests"
MAX_ACTIVATION_TIMEOUT = 300.0
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,99}")  # a node name, a package, a parameter
_EXE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]{0,99}")  # an executable's file name (no '/', not '..')
_HOST = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,39}")
_NAMESPACE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(/[A-Za-z_][A-Za-z0-9_]*)*")
_CLASS_REF = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*:[A-Za-z_][A-Za-z0-9_]*")
_LOG_LEVELS = ("", "debug", "info", "warn", "error", "fatal")
_PARAMS = ("component_class", "config", "inputs", "outputs", "fallbacks", "allowed_functions")


class RequestRefused(SugarError, ValueError):
    """A request the agent does not serve; its text is the reason sent back."""


def check_host_name(host: Any, where: str = "host") -> str:
    """`host` if it names a host agent (a letter, then letters, digits, '_'; at most 40), else InvalidConfig-like
    `RequestRefused` naming `where`."""
    if not isinstance(host, str) or not _HOST.fullmatch(host):
        raise RequestRefused(f"{where} {host!r:.60} is not a host name (a letter, then letters, digits or '_', "
                             "at most 40)")
    return host


def agent_node(host: str) -> str:
    return f"sugar_host_{host}"


def request_service(host: str) -> str:
    return f"/{agent_node(host)}/request"


def status_topic(host: str) -> str:
    return f"/{agent_node(host)}/status"


class TokenBucket:
    """At most `burst` requests at once, refilled at `rate` per second. Pure: time passed in."""

    def __init__(self, rate: float, burst: int, now: float) -> None:
        self.rate, self.burst = rate, burst
        self._tokens, self._at = float(burst), now

    def take(self, now: float) -> bool:
        self._tokens = min(float(self.burst), self._tokens + max(0.0, now - self._at) * self.rate)
        self._at = now
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True


def checked_params(text: str) -> dict[str, str]:
    """The component's parameters of a request (JSON object of name -> JSON text), checked."""
    if len(text) > MAX_PARAMS_CHARS:
        raise RequestRefused(f"params_json is {len(text)} characters, more than {MAX_PARAMS_CHARS}")
    try:
        data = json.loads(text or "{}")
    except (ValueError, RecursionError) as exc:
        raise RequestRefused(f"params_json is not JSON: {str(exc)[:100]}") from None
    if not isinstance(data, dict):
        raise RequestRefused(f"params_json must be a JSON object of parameter -> JSON text, got {type(data).__name__}")
    out: dict[str, str] = {}
    for name, value in data.items():
        if name not in _PARAMS:
            raise RequestRefused(f"params_json: {name!r:.60} is not a parameter of a component "
                                 f"({', '.join(_PARAMS)})")
        if not isinstance(value, str):
            raise RequestRefused(f"params_json: parameter '{name}' must be a string (of JSON), got "
                                 f"{type(value).__name__}")
        if name == "component_class":
            if value and not _CLASS_REF.fullmatch(value):
                raise RequestRefused(f"params_json: component_class {value!r:.80} is not 'module:Class'")
        elif value.strip():
            try:
                json.loads(value)
            except (ValueError, RecursionError) as exc:
                raise RequestRefused(f"params_json: parameter '{name}' is not JSON: {str(exc)[:100]}") from None
        out[name] = value
    return out


def checked_policy(text: str) -> RespawnPolicy:
    if not text:
        return RespawnPolicy()
    try:
        data = json.loads(text)
        if not isinstance(data, dict) or set(data) - {"max_retries", "stable_after", "backoff"}:
            raise RequestRefused("policy_json must be {max_retries, stable_after, backoff}")
        backoff = data.pop("backoff", None)
        if backoff is not None:
            if not isinstance(backoff, dict):
                raise RequestRefused("policy_json: backoff must be an object")
            data["backoff"] = Backoff(**backoff)
        return RespawnPolicy(**data)
    except RequestRefused:
        raise
    except (ValueError, TypeError, RecursionError, SugarError) as exc:
        raise RequestRefused(f"policy_json: {str(exc)[:160]}") from None


def checked_name(request: Any) -> tuple[str, str]:
    """The component name and namespace a request names."""
    name, namespace = str(request.name), str(request.node_namespace)
    if not _NAME.fullmatch(name):
        raise RequestRefused(f"name {name[:60]!r} is not a node name")
    if namespace and not _NAMESPACE.fullmatch(namespace):
        raise RequestRefused(f"namespace {namespace[:60]!r} is not a namespace (no slashes at the ends)")
    return name, namespace


@attrs.frozen
class StartRequest:
    """A start request, checked: what the agent may run (the executable still to be resolved on this host)."""

    name: str
    namespace: str
    package: str
    executable: str
    recipe_id: str
    log_level: str
    timeout: float
    params: dict[str, str]
    policy: RespawnPolicy
    activate: bool


def checked_start(request: Any) -> StartRequest:
    """`request` (a HostRequest start) checked, every field; `RequestRefused` naming the first wrong one."""
    name, namespace = checked_name(request)
    package, executable = str(request.package), str(request.executable)
    if not _NAME.fullmatch(package):
        raise RequestRefused(f"package {package[:60]!r} is not a package name")
    if not _EXE.fullmatch(executable) or executable in (".", ".."):
        raise RequestRefused(f"executable {executable[:60]!r} is not an executable's name (a path is never run)")
    recipe = str(request.recipe_id)
    if not re.fullmatch(r"[0-9a-f]{8}", recipe):
        raise RequestRefused(f"recipe_id {recipe[:20]!r} is not a recipe id")
    level = str(request.log_level).lower()
    if level not in _LOG_LEVELS:
        raise RequestRefused(f"log_level {level[:20]!r} is not one of {', '.join(_LOG_LEVELS[1:])}")
    timeout = float(request.activation_timeout)
    if not 0 < timeout <= MAX_ACTIVATION_TIMEOUT:
        raise RequestRefused(f"activation_timeout {timeout!r} is not seconds in (0, {MAX_ACTIVATION_TIMEOUT:g}]")
    return StartRequest(name, namespace, package, executable, recipe, level, timeout,
                        checked_params(str(request.params_json)), checked_policy(str(request.policy_json)),
                        bool(request.activate))
