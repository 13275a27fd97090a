#!/usr/bin/env bash
# `make lint`: ruff on everything; strict mypy on every Python package (pyproject.toml `files`),
# then on the tests, one test directory at a time (each has its own conftest.py). Tests call into
# rclpy, which is only partly annotated, so their untyped calls are allowed; and they check state
# that changes between two asserts (assert x.gave_up; ...; assert not x.gave_up), which mypy's
# narrowing of attributes calls unreachable, so those two codes are off for tests.
set -uo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=scripts/paths.sh
source scripts/paths.sh
rc=0
"$VENV/bin/ruff" check src bench || rc=1
scripts/env.sh mypy || rc=1
for tests in src/ros_sugar_core/test src/ros_sugar_monitor/test src/ros_sugar_examples/test; do
  scripts/env.sh mypy --allow-untyped-calls --disable-error-code unreachable \
    --disable-error-code comparison-overlap "$tests" || rc=1
done
exit $rc
