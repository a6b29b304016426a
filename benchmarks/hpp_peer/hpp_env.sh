#!/usr/bin/env bash
# Run a command with the environment HPP's cmeel wheels need:
# LD_LIBRARY_PATH -> <venv>/.../cmeel.prefix/lib, ROS_PACKAGE_PATH -> .../share.
# Usage: benchmarks/hpp_peer/hpp_env.sh COMMAND [ARGS...]
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="${HPP_VENV:-$HERE/.venv-hpp}"
SITE="$(ls -d "$VENV"/lib/python3*/site-packages | head -n1)"
PREFIX="$SITE/cmeel.prefix"
export LD_LIBRARY_PATH="$PREFIX/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export ROS_PACKAGE_PATH="$PREFIX/share${ROS_PACKAGE_PATH:+:$ROS_PACKAGE_PATH}"
exec "$@"
