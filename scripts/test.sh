#!/usr/bin/env bash
# colcon test with pytest in every Python package; fails on any failure, and on a package
# whose pytest ran no test (pytest's exit 5 must not pass silently).
# SUGAR_ENV=3.12 tests that interpreter's workspace (see scripts/paths.sh). The closing line also
# goes to $BUILD_BASE/sugar-test-summary.txt, for .ci/run to add up several runs.
set -o pipefail
cd "$(dirname "$0")/.."
# shellcheck source=scripts/paths.sh
source scripts/paths.sh
export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV PATH=$VENV/bin:$PATH
# shellcheck disable=SC1091
source "$INSTALL_BASE/setup.bash"
bash scripts/setup-browser.sh || exit 1  # headless Chromium for the sugar web browser tests (root + apt: installed)
rm -rf "$BUILD_BASE"/*/pytest.xml "$BUILD_BASE"/*/pytest-rerun.xml "$BUILD_BASE"/*/test_results \
  "$BUILD_BASE/sugar-test-summary.txt"
echo "test: $(python --version) in ${VENV#"$ROOT"/}"
run_tests() {  # run_tests [colcon options before --pytest-args...]
  colcon --log-base "$LOG_BASE" test --build-base "$BUILD_BASE" --install-base "$INSTALL_BASE" \
    --event-handlers console_direct+ --return-code-on-test-failure "$@" --pytest-args -p no:cacheprovider -q
}
# a package whose pytest the hang watchdog ended (faulthandler_timeout in its setup.cfg: the stacks
# are in its stderr above) runs once more; the other packages' results stand in their reports,
# which colcon test-result reads
run_tests
rc=$?
hung=$(grep -l "^Timeout (" "$LOG_BASE"/latest_test/*/stderr.log 2>/dev/null | xargs -r -n1 dirname | xargs -r -n1 basename)
if [ -n "$hung" ]; then
  # shellcheck disable=SC2086
  echo "test: a test of" $hung "hung (its threads' stacks are above): running that package once more" >&2
  # shellcheck disable=SC2086
  run_tests --packages-select $hung
  rc=$?
fi
colcon test-result --test-result-base "$BUILD_BASE" --verbose
result_rc=$?
# a test that failed is run once more, alone (at most MAX_RERUN of them, else the failures stand): one that
# passes then is reported as flaky, by name, and does not fail the run; one that fails again does
MAX_RERUN=8
reruns=$(python - "$BUILD_BASE" "$MAX_RERUN" <<'PY'
import os, sys, xml.etree.ElementTree as E
build, limit = sys.argv[1], int(sys.argv[2])
found = []
for pkg in sorted(os.listdir("src")):
    path = f"{build}/{pkg}/pytest.xml"
    if not os.path.exists(path):
        continue
    for case in E.parse(path).getroot().iter("testcase"):
        if case.find("failure") is None and case.find("error") is None:
            continue
        parts = case.get("classname", "").split(".")
        parts = parts[1:] if parts[:1] == [pkg] else parts  # colcon names them <package>.test.test_x
        for cut in range(len(parts), 0, -1):  # the module is the longest prefix that is a file
            module = "/".join(parts[:cut]) + ".py"
            if os.path.exists(f"src/{pkg}/{module}"):
                found.append(f"{pkg} {'::'.join([module, *parts[cut:], case.get('name', '')])}")
                break
print("\n".join(found) if 0 < len(found) <= limit else "")
PY
)
if [ -n "$reruns" ]; then
  echo "test: running the $(echo "$reruns" | wc -l) failed test(s) once more, alone" >&2
  for pkg in $(echo "$reruns" | cut -d' ' -f1 | sort -u); do
    # shellcheck disable=SC2046
    (cd "src/$pkg" && python -m pytest -p no:cacheprovider -q --junitxml="$BUILD_BASE/$pkg/pytest-rerun.xml" \
      $(echo "$reruns" | awk -v p="$pkg" '$1 == p {print $2}'))
  done
fi
# per package: a report must exist and count at least one test; then one closing line for all
python - "$BUILD_BASE" "$(colcon list --names-only --base-paths src | tr '\n' ' ')" <<'PY'
import os, sys, xml.etree.ElementTree as E
passed = failed = skipped = 0
missing = False
fixed_by_rerun = []
build = sys.argv[1]
for pkg in sys.argv[2].split():
    if not os.path.exists(f"src/{pkg}/setup.py"):
        continue  # not a Python package
    path = f"{build}/{pkg}/pytest.xml"
    if not os.path.exists(path):
        print(f"test: {pkg} produced no pytest report", file=sys.stderr)
        missing = True
        continue
    root = E.parse(path).getroot()
    suite = root if root.tag == "testsuite" else root.find("testsuite")
    n, f, e, s = (int(suite.get(k, 0)) for k in ("tests", "failures", "errors", "skipped"))
    rerun = f"{build}/{pkg}/pytest-rerun.xml"
    if os.path.exists(rerun) and f + e:
        again = [c for c in E.parse(rerun).getroot().iter("testcase")]
        ok = [c for c in again if c.find("failure") is None and c.find("error") is None and c.find("skipped") is None]
        for c in ok:
            print(f"test: {pkg}: FLAKY: {c.get('classname')}::{c.get('name')} failed, then passed when run alone")
        flaky = min(len(ok), f + e)
        f, e = (f - flaky, e) if f >= flaky else (0, e - (flaky - f))
        fixed_by_rerun.append(flaky)
    print(f"test: {pkg} ran {n - s} tests")
    if n - s == 0:
        print(f"test: {pkg} ran no test", file=sys.stderr)
        missing = True
    passed, failed, skipped = passed + n - f - e - s, failed + f + e, skipped + s
line = f"{passed} passed, {failed} failed, {skipped} skipped"
print(line)
with open(f"{build}/sugar-test-summary.txt", "w") as f:
    f.write(line + "\n")
sys.exit(1 if missing else 2 if failed else 0)
PY
status=$?
# the summary decides, and it counts a failed test that passed when run alone as passed (named above)
[ $status -eq 0 ]  # (not $rc / $result_rc: they count a failure that passed on its rerun)
