"""The floor of a bring-up: ``_raw_node.py <name>``, a plain rclpy node serving ``<name>/get_state`` and
``<name>/change_state`` (lifecycle_msgs types, answered at once: no lifecycle behind them), so that the
Launcher's own readiness check (`LifecycleClient.wait_ready`) can wait for it. Exits 0 on SIGINT/SIGTERM."""

from __future__ import annotations

import sys

import rclpy
from _raw_spin import spin
from lifecycle_msgs.srv import ChangeState, GetState


def main() -> int:
    name = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node(name)

    def get_state(_request: GetState.Request, response: GetState.Response) -> GetState.Response:
        response.current_state.label = "active"
        return response

    def change_state(_request: ChangeState.Request, response: ChangeState.Response) -> ChangeState.Response:
        response.success = True
        return response

    node.create_service(GetState, f"{name}/get_state", get_state)
    node.create_service(ChangeState, f"{name}/change_state", change_state)
    return spin(node)


if __name__ == "__main__":
    raise SystemExit(main())
