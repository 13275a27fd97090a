"""The Launcher's LifecycleClient against a real server whose change_state answers are lost.

rmw_fastrtps drops a reply to a client it has not matched yet; here the server's change_state
callback is a coroutine that makes the transition and then never returns, so no answer is sent.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from lifecycle_msgs.msg import State
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.context import Context
from rclpy.node import Node
from rclpy.task import Future

from ros_sugar.core.lifecycle_client import LifecycleClient
from ros_sugar.testing import Spinning

GOAL = {"configure": "inactive", "activate": "active"}


class MuteLifecycleServer:
    """get_state answers the state; change_state makes the transition (if `serves`) and never answers."""

    def __init__(self, node: Node, serves: bool) -> None:
        self.state, self.requests, self._serves = "unconfigured", 0, serves
        self._never: Future = Future()
        node.create_service(GetState, "/mute/get_state", self._get)
        # a group of its own: the pending coroutine must not hold get_state's (the default, exclusive) group
        node.create_service(ChangeState, "/mute/change_state", self._change, callback_group=ReentrantCallbackGroup())

    def _get(self, request: GetState.Request, response: GetState.Response) -> GetState.Response:
        response.current_state = State(label=self.state)
        return response

    async def _change(self, request: ChangeState.Request, response: ChangeState.Response) -> ChangeState.Response:
        self.requests += 1
        if self._serves:
            self.state = GOAL[request.transition.label]
        await self._never  # the answer is lost
        return response


@pytest.fixture
def nodes(ros_context: Context) -> Iterator[tuple[Node, Node]]:
    server, client = Node("mute", context=ros_context), Node("launcher", context=ros_context)
    with Spinning(ros_context, server, client):
        yield server, client
    server.destroy_node()
    client.destroy_node()


def test_a_transition_whose_answer_is_lost_is_seen_done_in_the_state(nodes: tuple[Node, Node]) -> None:
    server_node, client_node = nodes
    server = MuteLifecycleServer(server_node, serves=True)
    client = LifecycleClient(client_node, "/mute")
    try:
        assert client.wait_ready(time.monotonic() + 20.0, alive=lambda: True)
        assert client.change("configure", time.monotonic() + 20.0)  # False at the deadline without the state look
        assert client.change("activate", time.monotonic() + 20.0)
        assert server.state == "active" and server.requests == 2  # each sent once
    finally:
        client.destroy()


def test_a_transition_neither_answered_nor_done_fails_at_its_deadline(nodes: tuple[Node, Node]) -> None:
    server_node, client_node = nodes
    server = MuteLifecycleServer(server_node, serves=False)
    client = LifecycleClient(client_node, "/mute")
    try:
        assert client.wait_ready(time.monotonic() + 20.0, alive=lambda: True)
        deadline = time.monotonic() + 3.0
        assert not client.change("configure", deadline)
        assert time.monotonic() >= deadline
        assert server.state == "unconfigured" and server.requests == 1
    finally:
        client.destroy()
