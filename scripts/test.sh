#!/usr/bin/env bash
# colcon test with pytest in every Python package; fails on any failure, and on a package
# whose pytest ran no test (pytest's exit 5 must not pass silently).
set -o pipefail
cd "$(dirname "$0")/.."
export AMENT_PREFIX_PATH=$PWD/.venv CMAKE_PREFIX_PATH=$PWD/.venv PATH=$PWD/.venv/bin:$PATH
# shellcheck disable=SC1091
source install/setup.bash
rm -rf build/*/pytest.xml build/*/test_results
colcon test --event-handlers console_direct+ --return-code-on-test-failure \
  --pytest-args -p no:cacheprovider -q
rc=$?
colcon test-result --verbose
result_rc=$?
status=0
for pkg in $(colcon list --names-only --base-paths src); do
  [ -f "src/$pkg/setup.py" ] || continue
  xml=build/$pkg/pytest.xml
  if [ ! -f "$xml" ]; then
    echo "test: $pkg produced no pytest report" >&2; status=1; continue
  fi
  count=$(python3 -c "import sys, xml.etree.ElementTree as E; r=E.parse(sys.argv[1]).getroot(); s=r if r.tag=='testsuite' else r.find('testsuite'); print(int(s.get('tests', 0)) - int(s.get('skipped', 0)))" "$xml")
  echo "test: $pkg ran $count tests"
  [ "$count" -gt 0 ] || { echo "test: $pkg ran no test" >&2; status=1; }
done
[ $rc -eq 0 ] && [ $result_rc -eq 0 ] && [ $status -eq 0 ]
