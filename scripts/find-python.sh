#!/usr/bin/env bash
# Print the path of a working CPython X.Y (default 3.12) with its headers, or exit 1 saying none.
#   scripts/find-python.sh 3.12
# Looks at $PYTHON_X_Y (e.g. PYTHON_3_12), pythonX.Y on PATH, pyenv's versions (without needing
# the shim to be activated), then the usual system places. A candidate counts only if it runs,
# reports that version, and can build a venv.
set -uo pipefail
want=${1:-3.12}
var=PYTHON_${want//./_}
candidates=()
[ -n "${!var:-}" ] && candidates+=("${!var}")
found=$(command -v "python$want" 2>/dev/null) && candidates+=("$found")
pyenv_root=${PYENV_ROOT:-$HOME/.pyenv}
while IFS= read -r p; do candidates+=("$p"); done < <(ls -d "$pyenv_root"/versions/"$want".*/bin/python"$want" 2>/dev/null | sort -rV)
candidates+=("/usr/bin/python$want" "/usr/local/bin/python$want" "/opt/python/cp${want//./}-cp${want//./}/bin/python$want")
for py in "${candidates[@]}"; do
  [ -x "$py" ] || continue
  # shellcheck disable=SC2016
  "$py" -c 'import sys, sysconfig, os, venv, ensurepip
ok = sys.implementation.name == "cpython" and "%d.%d" % sys.version_info[:2] == sys.argv[1]
sys.exit(not (ok and os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h"))))' "$want" \
    >/dev/null 2>&1 || continue
  "$py" -c 'import sys; print(sys.executable)'
  exit 0
done
echo "find-python: no working CPython $want (with venv and headers) found; set $var=/path/to/python$want" >&2
exit 1
