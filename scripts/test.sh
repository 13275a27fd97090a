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
# per package: a report must exist and count at least one test; then one closing line for all
python3 - "$(colcon list --names-only --base-paths src | tr '\n' ' ')" <<'PY'
import os, sys, xml.etree.ElementTree as E
passed = failed = skipped = 0
missing = False
for pkg in sys.argv[1].split():
    if not os.path.exists(f"src/{pkg}/setup.py"):
        continue  # not a Python package
    path = f"build/{pkg}/pytest.xml"
    if not os.path.exists(path):
        print(f"test: {pkg} produced no pytest report", file=sys.stderr)
        missing = True
        continue
    root = E.parse(path).getroot()
    suite = root if root.tag == "testsuite" else root.find("testsuite")
    n, f, e, s = (int(suite.get(k, 0)) for k in ("tests", "failures", "errors", "skipped"))
    print(f"test: {pkg} ran {n - s} tests")
    if n - s == 0:
        print(f"test: {pkg} ran no test", file=sys.stderr)
        missing = True
    passed, failed, skipped = passed + n - f - e - s, failed + f + e, skipped + s
print(f"{passed} passed, {failed} failed, {skipped} skipped")
sys.exit(1 if missing else 0)
PY
status=$?
[ $rc -eq 0 ] && [ $result_rc -eq 0 ] && [ $status -eq 0 ]
