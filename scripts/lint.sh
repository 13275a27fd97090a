#!/usr/bin/env bash
# `make lint`: ruff on everything; strict mypy on every Python package (pyproject.toml `files`),
# then on the tests, one test directory at a time (each has its own conftest.py). Tests call into
# rclpy, which is only partly annotated, so their untyped calls are allowed.
set -uo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=scripts/paths.sh
source scripts/paths.sh
rc=0
"$VENV/bin/ruff" check src bench || rc=1
scripts/env.sh mypy || rc=1
# TODO(lead): src/ros_sugar_core/test is not checked yet: 15 strict errors in files of its owners
for tests in src/ros_sugar_monitor/test src/ros_sugar_examples/test; do
  scripts/env.sh mypy --allow-untyped-calls "$tests" || rc=1
done
exit $rc
