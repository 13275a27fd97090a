"""``<name>/execute_method``: a component's ``@component_action`` methods called over ROS.

A request names the method and gives its keyword arguments as JSON. It is refused, with the reason
as its answer and nothing run, when the name is not a ``@component_action``, the action needs the
component ACTIVE and it is not, or the JSON is too large (`MAX_KWARGS_JSON`), malformed, not an
object or nested deeper than `MAX_DEPTH`. The call runs on the component's call runner with
``config.action_timeout``; the service answers when it is done, without holding the executor.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import json
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from .. import _json as J
from .._shown import shown
from ..errors import SerializationError
from ..io.msg_json import to_json_value
from ..limits import MAX_DEPTH, nesting_depth
from ..utils.component_action import find_component_action
from .action_runner import RunnerFull, Status

if TYPE_CHECKING:
    from .base_component import BaseComponent

__all__ = ["MAX_KWARGS_JSON", "execute_method"]

MAX_KWARGS_JSON = 65536  # bytes of an execute_method request's kwargs_json


class _Refused(Exception):
    """An execute_method request refused before anything ran (the text is the answer)."""


def _requested_call(self: BaseComponent, request: Any) -> Callable[[], Any]:
    """The call an ExecuteMethod request asks for; `_Refused` with the reason if it may not run."""
    name = request.name
    action = find_component_action(type(self), name)
    if action is None:  # the name is the caller's: shown short (a 120 kB name is not echoed whole)
        raise _Refused(f"{shown(name)} is not a @component_action of component '{self.component_name}'; "
                       f"its actions are: {', '.join(self.action_names())}")
    if action._action_active and self.lifecycle_state != "active":
        raise _Refused(f"'{name}' needs component '{self.component_name}' active; it is {self.lifecycle_state}")
    text = request.kwargs_json
    if len(text.encode()) > MAX_KWARGS_JSON:
        raise _Refused(f"'{name}': kwargs_json is {len(text.encode())} bytes; the limit is {MAX_KWARGS_JSON}")
    try:
        kwargs = J.loads(text, f"'{name}': kwargs_json") if text.strip() else {}
    except SerializationError as exc:
        raise _Refused(str(exc)) from exc
    if not isinstance(kwargs, dict):
        raise _Refused(f"'{name}': kwargs_json must be a JSON object, got {text[:60]}")
    if nesting_depth(kwargs) > MAX_DEPTH:
        raise _Refused(f"'{name}': kwargs_json is nested deeper than {MAX_DEPTH} levels")
    method = getattr(self, name)
    return lambda: method(**kwargs)

async def execute_method(self: BaseComponent, request: Any, response: Any) -> Any:
    """Serve one ExecuteMethod request of component `self` (see the module docstring)."""
    response.success, response.error_msg, response.response_json = False, "", ""
    try:
        call = _requested_call(self, request)
        job = self._call_runner.submit(call, label=f"{self.component_name}.{request.name}",
                                       timeout=self.config.action_timeout)
    except (_Refused, RunnerFull) as exc:
        response.error_msg = str(exc)
        return response
    except Exception as exc:  # whatever else goes wrong, the caller gets an answer and the node lives
        response.error_msg = f"'{request.name[:60]}' could not be handled: {type(exc).__name__}: {exc}"
        self.get_logger().error(f"component '{self.component_name}': execute_method {response.error_msg}")
        return response
    await self._awaited(job)
    if job.status is Status.RAISED:
        self.get_logger().error(f"component '{self.component_name}': action {job.describe()}")
    if job.status not in (Status.SUCCEEDED, Status.FAILED):
        response.error_msg = job.describe()
        return response
    try:
        response.response_json = _result_json(job.value)
    except Exception as exc:  # RecursionError too: the answer goes out, the executor lives
        response.error_msg = f"'{request.name}' returned a result that is not JSON-serializable: {exc}"
        return response
    response.success = job.succeeded
    if not job.succeeded:
        response.error_msg = f"'{request.name}' returned False"
    return response

def _result_json(value: Any) -> str:
    """An execute_method result as JSON; ValueError if it is nested deeper than MAX_DEPTH (a cyclic value is
    infinitely deep), has NaN or infinities, or is not JSON-friendly."""
    if nesting_depth(value) > MAX_DEPTH:
        raise ValueError(f"it is nested deeper than {MAX_DEPTH} levels")
    return json.dumps(to_json_value(value), allow_nan=False)
