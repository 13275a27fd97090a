"""The flagship recipe's figures: the recipe (ros_sugar_examples.demo) sets them, its checks
(ros_sugar_examples.harness) expect them. Here, below both, so that neither imports the other's module.
"""

ZONE = (3.0, 5.0)  # metres along x
LIDAR_VERIFY_FOR = 1.0  # seconds: the scan filter's reset holds this long (well before the hung step)
CAMERA_RESTARTS = 3  # the camera's fallbacks: restarts before its shutdown
CAMERA_VERIFY_FOR = 1.0  # seconds: a camera restart is a recovery once the camera stayed healthy this long
CAMERA_GIVEUP = "camera given up: driving on without it"
