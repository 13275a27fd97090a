"""Run by test_multihost.py on host B: hostile requests to the agent there; prints one JSON line of results."""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.utilities import try_shutdown

from ros_sugar.core.service_call import call_until_answered, wait_answer
from ros_sugar.core.spin_thread import SpinThread
from ros_sugar.testing.waiting import wait_for
from ros_sugar_monitor.host_requests import request_service
from ros_sugar_msgs.srv import HostRequest

START = HostRequest.Request.OP_START
BASE: dict[str, Any] = {"op": START, "recipe_id": "0badf00d", "name": "intruder", "package": "ros_sugar_monitor",
                        "executable": "component", "activation_timeout": 5.0}
CASES: dict[str, dict[str, Any]] = {
    "outside the index": {"executable": "bash"},
    "a path": {"executable": "/bin/sh"},
    "a relative path": {"package": "..", "executable": "../../../bin/sh"},
    "a command line": {"executable": "component; touch /tmp/owned"},
    "huge params": {"params_json": json.dumps({"config": "[" + "1," * 200_000 + "1]"})},
    "malformed params": {"params_json": "{not json"},
    "a param that is no parameter": {"params_json": json.dumps({"evil:\n  x": "1"})},
    "a param that is not JSON": {"params_json": json.dumps({"config": "{nope"})},
    "a bad class": {"params_json": json.dumps({"component_class": "os:system('x')"})},
    "a bad name": {"name": "../etc"},
    "an unknown op": {"op": "exec"},
    "a second instance": {"name": "arm", "recipe_id": "0badf00d"},
}


def main(host: str) -> None:
    context = Context()
    rclpy.init(args=["hostile"], context=context)
    node = Node("mh_hostile", context=context)
    client = node.create_client(HostRequest, request_service(host))
    spin = SpinThread(context, node, name="hostile")
    results: dict[str, Any] = {}
    try:
        first = call_until_answered(client, HostRequest.Request(op="status"), time.monotonic() + 15.0, attempt=1.0)
        assert first is not None, "the agent did not answer"
        for case, fields in CASES.items():
            answer = call_until_answered(client, HostRequest.Request(**{**BASE, **fields}), time.monotonic() + 10.0,
                                         attempt=2.0)
            results[case] = None if answer is None else [answer.ok, answer.reason]
        # waves of 8 (the service's queue holds 10: DDS drops what is beyond), as fast as they are answered
        sent, answered = 0, []
        for _ in range(15):
            futures = [client.call_async(HostRequest.Request(op="status")) for _ in range(8)]
            sent += len(futures)
            deadline = time.monotonic() + 5.0
            answered += [f.result() for f in futures if wait_answer(f, deadline) and f.result() is not None]
        results["flood"] = {"sent": sent, "answered": len(answered),
                            "refused": sum(not a.ok and "too many" in a.reason for a in answered)}


        def served() -> Any:  # the bucket refills at its rate: asked again until served
            answer = call_until_answered(client, HostRequest.Request(op="status"), time.monotonic() + 5.0, attempt=2.0)
            return answer if answer is not None and answer.ok else None

        last = wait_for(served, 15.0, poll=0.2, what="a status request served after the flood")
        results["after"] = [last.ok, json.loads(last.detail_json or "{}")]
    finally:
        spin.close(5.0)
        try_shutdown(context=context)
    print("HOSTILE " + json.dumps(results), flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
