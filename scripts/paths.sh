# Sourced by the other scripts: where this interpreter's venv and colcon bases live.
# SUGAR_ENV empty (the default): .venv build install log. SUGAR_ENV=3.12: .venv-3.12 build-3.12
# install-3.12 log-3.12, so that a second interpreter's workspace never clobbers the first.
ROOT=${ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
SUGAR_SUFFIX=${SUGAR_ENV:+-$SUGAR_ENV}
VENV=$ROOT/.venv$SUGAR_SUFFIX
BUILD_BASE=$ROOT/build$SUGAR_SUFFIX
INSTALL_BASE=$ROOT/install$SUGAR_SUFFIX
LOG_BASE=$ROOT/log$SUGAR_SUFFIX
