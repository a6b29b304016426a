#!/usr/bin/env bash
# Create (or reuse) the HPP peer virtualenv at benchmarks/hpp_peer/.venv-hpp.
#
# HPP's Python wheels need pinocchio 4.1, which conflicts with taskc's pin 3.8,
# so they live in their own venv. Idempotent: re-running only checks the
# pinned packages are importable and reinstalls them if not.
#
# Usage: bash benchmarks/hpp_peer/setup_hpp_venv.sh [PYTHON]   (default python3)
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="${HPP_VENV:-$HERE/.venv-hpp}"
PY="${1:-python3}"
PKGS=(hpp-python==9.0.2 hpp-tutorial==9.0.2 example-robot-data==6.0.0)

if [ ! -x "$VENV/bin/python" ]; then
    echo "[hpp-venv] creating $VENV with $("$PY" --version 2>&1)" >&2
    "$PY" -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
fi

check() {
    "$VENV/bin/python" - "${PKGS[@]}" <<'PY'
import sys
from importlib.metadata import version, PackageNotFoundError
for spec in sys.argv[1:]:
    name, want = spec.split("==")
    try:
        have = version(name)
    except PackageNotFoundError:
        sys.exit(1)
    if have != want:
        sys.exit(1)
PY
}

if ! check; then
    echo "[hpp-venv] installing ${PKGS[*]}" >&2
    "$VENV/bin/python" -m pip install --quiet "${PKGS[@]}"
fi

# Smoke test: the bindings import with the library/package paths set.
"$HERE/hpp_env.sh" "$VENV/bin/python" -c "import pyhpp.manipulation" \
    && echo "[hpp-venv] ready: $VENV" >&2
