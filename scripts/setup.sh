#!/usr/bin/env bash
# Set up the Sugar workspace from nothing: venv, pinned ROS 2 Jazzy wheels, the CMake path fix,
# colcon build. Every step is skipped when its inputs have not changed, so a second run is a no-op.
#   PYTHON=/path/to/python3.12   the interpreter of the venv (default python3)
#   SUGAR_ENV=3.12               a workspace of its own: .venv-3.12, build-3.12, install-3.12, log-3.12;
#                                without PYTHON, scripts/find-python.sh finds that version
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
# shellcheck source=scripts/paths.sh
source scripts/paths.sh
die() { echo "setup: $*" >&2; exit 1; }
step() { echo "setup: $*"; }

PY=${PYTHON:-python3}
if [ -z "${PYTHON:-}" ] && [[ ${SUGAR_ENV:-} =~ ^3\.[0-9]+$ ]]; then
  # SUGAR_ENV=3.12 alone: that version's interpreter, wherever it is
  PY=$(scripts/find-python.sh "$SUGAR_ENV") || exit 1
fi

# --- prerequisites, named with the Debian package that provides them ---------------------------
command -v "$PY" >/dev/null || die "no '$PY' on PATH: install python3 (apt-get install python3)"
version=$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)
case "$version" in
  3.11|3.12) ;;
  "") die "'$PY' does not run: install python3 (apt-get install python3), or set PYTHON=/path/to/python3.11" ;;
  *) die "Python $version found: the ROS 2 Jazzy wheels need CPython 3.11 or 3.12 (set PYTHON=...)" ;;
esac
if [[ ${SUGAR_ENV:-} =~ ^3\.[0-9]+$ ]] && [ "$SUGAR_ENV" != "$version" ]; then
  die "SUGAR_ENV=$SUGAR_ENV names Python $SUGAR_ENV, but '$PY' is $version (unset PYTHON, or point it at a python$SUGAR_ENV)"
fi
"$PY" -c 'import venv, ensurepip' 2>/dev/null \
  || die "'$PY -m venv' cannot work (no ensurepip): apt-get install python3-venv"
command -v cmake >/dev/null || die "no 'cmake' on PATH: apt-get install cmake"
command -v cc >/dev/null || command -v gcc >/dev/null || die "no C compiler: apt-get install build-essential"
command -v c++ >/dev/null || command -v g++ >/dev/null || die "no C++ compiler: apt-get install g++"
"$PY" -c 'import sysconfig, os, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
  || die "no Python headers (Python.h): apt-get install python3-dev"

# --- venv and pinned wheels ------------------------------------------------------------------
REQ=scripts/requirements.txt
STAMP=$VENV/.sugar-requirements
want=$(sha256sum "$REQ" | cut -d' ' -f1)
have=$("$VENV/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)
if [ -n "$have" ] && [ "$have" != "$version" ]; then
  # a venv of another interpreter (and the colcon bases built with it) would be silently reused
  step "$VENV is Python $have, $PY is $version: recreating it and its colcon bases"
  rm -rf "$VENV" "$BUILD_BASE" "$INSTALL_BASE"
fi
if [ ! -x "$VENV/bin/python" ]; then
  step "creating $VENV (Python $version)"
  "$PY" -m venv "$VENV"
fi
if [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ]; then
  step "installing pinned wheels from $REQ (about 300 MB)"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ" 2> >(grep -v "is ignored: it is neither" >&2)
  echo "$want" > "$STAMP"
  rm -f "$VENV/.sugar-cmake-fixed"
fi

# --- the one path fix: wheels' CMake exports name the build machine's interpreter --------------
if [ ! -f "$VENV/.sugar-cmake-fixed" ]; then
  step "rewriting /opt/python/cp3xx paths in the wheels' CMake exports"
  "$VENV/bin/python" - "$VENV" <<'PYFIX'
import pathlib, re, sys, sysconfig
import numpy
venv = pathlib.Path(sys.argv[1])
include = sysconfig.get_paths()["include"]
numpy_include = numpy.get_include()
pattern = re.compile(r"/opt/python/cp3\d+-cp3\d+/(include/python3\.\d+|lib/python3\.\d+/site-packages/numpy/_core/include)")
def replace(m: "re.Match[str]") -> str:
    return include if m.group(1).startswith("include") else numpy_include
for f in (venv / "share").rglob("*.cmake"):
    text = f.read_text()
    fixed = pattern.sub(replace, text)
    if fixed != text:
        f.write_text(fixed)
PYFIX
  touch "$VENV/.sugar-cmake-fixed"
fi

# --- colcon build, skipped when no source file changed since the last good build --------------
BUILT=$INSTALL_BASE/.sugar-built
# (caches that running the tests writes into src/ do not count as changes)
sources=$(find src colcon.meta \( -name __pycache__ -o -name .hypothesis -o -name .pytest_cache \
          -o -name '*.egg-info' \) -prune -o -type f -newer "$BUILT" -print 2>/dev/null | head -1 || true)
if [ ! -f "$BUILT" ] || [ -n "$sources" ]; then
  step "colcon build"
  export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV PATH=$VENV/bin:$PATH
  log=$LOG_BASE/sugar-build.txt
  mkdir -p "$LOG_BASE"
  if ! colcon --log-base "$LOG_BASE" build --build-base "$BUILD_BASE" --install-base "$INSTALL_BASE" \
      --metas colcon.meta --event-handlers console_cohesion- >"$log" 2>&1; then
    grep -E "CMake Error|Error|error:|Failed" "$log" | head -20 >&2 || true
    die "colcon build failed; the whole log is $log"
  fi
  touch "$BUILT"
fi
step "up to date (source ${INSTALL_BASE#"$ROOT"/}/setup.bash, or use scripts/env.sh <command>)"
