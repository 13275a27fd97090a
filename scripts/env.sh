#!/usr/bin/env bash
# Run a command in the workspace's ROS environment: scripts/env.sh python -c 'import rclpy'.
cd "$(dirname "$0")/.."
export AMENT_PREFIX_PATH=$PWD/.venv CMAKE_PREFIX_PATH=$PWD/.venv
export PATH=$PWD/.venv/bin:$PATH
# shellcheck disable=SC1091
source install/setup.bash
cd "$OLDPWD"
exec "$@"
