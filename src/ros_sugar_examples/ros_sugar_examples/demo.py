"""`make demo`: the flagship recipe on the real Launcher, one process per component.

A simulated robot (components.py): a battery draining as it drives, on ``/battery_level``; odometry on ``/odom``
integrating the navigator's ``/cmd_vel``, a navigator, a flaky lidar driver, and a camera driver whose
sensor link fails for good. What the recipe says:

- the mission (a goal on ``/demo/go``) sends the navigator there (`navigate_to`, its arguments
  read from the message);
- entering the zone (3 m <= x <= 5 m) fires once (``on_change``) and logs;
- a low battery (< 15) slows the navigator down, a critical one (< 10) stops it (its own
  `stop`: zero velocity; the component stays ACTIVE);
- the lidar driver's scan filter failures are reset by its fallbacks (retried, backing off; a reset
  is a recovery once the filter held for ``LIDAR_VERIFY_FOR`` after it);
- the camera driver's lost link (a fault that a restart does not fix) escalates as its fallbacks say:
  `CAMERA_RESTARTS` restarts, each judged unverified (the failure is back inside ``CAMERA_VERIFY_FOR``),
  then its shutdown, then the give-up (``on_giveup``: a log line), in one recovery episode;
- a hung step (over ``step_timeout``) is reported, and the Monitor's health policy restarts it;
- a crashed process is respawned and brought to ACTIVE again (``on_process_fail``).

Its figures (the zone, the camera's restarts, ...) are in ros_sugar_examples.scenario, which the checks
read too. `main()` runs it and checks it from outside (ros_sugar_examples.harness): a timeline, a summary
table, ``demo-output/timeline.json`` and ``demo-output/timeline.png``; exit 0 when the robot behaved
as written, 1 otherwise, 128 + the signal on SIGINT/SIGTERM (everything shut down first).
"""

from __future__ import annotations

import sys

from ros_sugar import actions
from ros_sugar.core import Action, Backoff, BaseComponentConfig, ComponentFallbacks, Event, Fallback
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.health import RestartPolicy

from .components import BatterySimulator, CameraDriver, LidarDriver, Navigator, Odometry
from .scenario import CAMERA_GIVEUP, CAMERA_RESTARTS, CAMERA_VERIFY_FOR, LIDAR_VERIFY_FOR, ZONE

__all__ = ["CAMERA_GIVEUP", "CAMERA_RESTARTS", "CAMERA_VERIFY_FOR", "LIDAR_VERIFY_FOR", "ZONE", "main", "recipe"]


def recipe(*, multiprocessing: bool = True) -> Launcher:
    """The flagship recipe, as a user writes it (`multiprocessing=False`: every component in this process)."""
    go = Topic(name="/demo/go", msg_type="geometry_msgs/msg/Point", data_timeout=None)
    battery_level = Topic(name="/battery_level", msg_type=Float32)
    odom = Topic(name="/odom", msg_type="nav_msgs/msg/Odometry")
    cmd_vel = Topic(name="/cmd_vel", msg_type="geometry_msgs/msg/Twist")

    steady = BaseComponentConfig(loop_rate=20, status_rate=5)
    battery = BatterySimulator("battery", config=BaseComponentConfig(loop_rate=5), inputs=[cmd_vel],
                               outputs=[battery_level])
    odometry = Odometry("odometry", config=steady, inputs=[cmd_vel], outputs=[odom])
    navigator = Navigator("navigator", config=steady, inputs=[odom], outputs=[cmd_vel])
    lidar = LidarDriver("lidar_driver", inputs=[go], config=BaseComponentConfig(  # a step over 0.5 s is hung
        loop_rate=20, status_rate=5, step_timeout=0.5, heartbeat_timeout=2.0,
        fallback_backoff=Backoff(initial=0.2, max_delay=1.0)))
    lidar.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(
        [Action(lidar.reset_algorithm), Action(lidar.restart)], max_retries=2, verify_for=LIDAR_VERIFY_FOR))
    camera = CameraDriver("camera", inputs=[go], config=steady)
    camera.fallbacks = ComponentFallbacks(  # Sugarcoat's example, and what to do when it is spent
        on_component_fail=Fallback([Action(camera.restart), Action(camera.shutdown)], max_retries=CAMERA_RESTARTS,
                                   verify_for=CAMERA_VERIFY_FOR),
        on_giveup=Fallback(actions.log(msg=CAMERA_GIVEUP)))
    if not multiprocessing:
        lidar.crash_exits_process = False  # one process for all: the driver's crash cannot end it

    x = odom.msg.pose.pose.position.x
    mission = Event(go.msg.x > 0.0, handle_once=True, name="mission")
    zone_entered = Event((x >= ZONE[0]) & (x <= ZONE[1]), on_change=True, name="zone_entered")
    low_battery = Event(battery_level.msg.data < 15.0, on_change=True, name="low_battery")
    battery_critical = Event(battery_level.msg.data < 10.0, on_change=True, name="battery_critical")

    # the Monitor restarts a component that reports a failure for 1 s (its fallbacks did not fix it)
    launcher = Launcher(health_policy=RestartPolicy(failure_timeout=1.0, lifecycle_deadline=1.5, stable_after=1.0,
                                                    backoff=Backoff(initial=0.5, max_delay=2.0)))
    launcher.add_pkg(components=[battery, odometry, navigator, lidar, camera], multiprocessing=multiprocessing,
                     events_actions={
                         mission: Action(navigator.navigate_to, kwargs={"x": go.msg.x, "y": go.msg.y}),
                         zone_entered: actions.log(msg="entered the inspection zone"),
                         low_battery: Action(navigator.slow_down),
                         battery_critical: [actions.log(msg="battery critical: stopping the robot"),
                                            Action(navigator.stop)],
                     })
    launcher.on_process_fail(max_retries=3, backoff=Backoff(initial=0.5, max_delay=2.0), stable_after=2.0)
    return launcher


def main() -> int:
    from .harness import run

    return run(recipe(multiprocessing=True), argv=sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
