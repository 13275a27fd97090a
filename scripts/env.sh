#!/usr/bin/env bash
# Run a command in the workspace's ROS environment: scripts/env.sh python -c 'import rclpy'.
# SUGAR_ENV=3.12 uses that interpreter's workspace (see scripts/paths.sh).
# shellcheck source=scripts/paths.sh
source "$(dirname "$0")/paths.sh"
export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV
export PATH=$VENV/bin:$PATH
# shellcheck disable=SC1091
source "$INSTALL_BASE/setup.bash"
exec "$@"
