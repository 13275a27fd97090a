#!/usr/bin/env bash
# Headless Chromium for the browser tests of `sugar web` (src/ros_sugar_monitor/test/test_web_browser.py),
# from Debian's packages: installed when absent and this user is root with apt-get; quick when installed.
# Otherwise it says what to install; the tests then fail saying the same.
set -euo pipefail
if command -v chromium >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "setup-browser: installing chromium (Debian's package) for the sugar web browser tests"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >/dev/null
  apt-get install -y -qq chromium >/dev/null
  command -v chromium >/dev/null || { echo "setup-browser: chromium did not install" >&2; exit 1; }
else
  echo "setup-browser: no chromium: the sugar web browser tests will fail; install it as root:" \
       "apt-get install -y chromium" >&2
fi
