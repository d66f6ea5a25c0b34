#!/usr/bin/env bash
# Make (once) the Python virtual environment the ground-station tests use, with pymavlink
# pinned, and print its python's path on stdout. Idempotent and quick when the venv is
# already right; safe to call from several test processes at once (flock). Fails loudly,
# with pip's output on stderr, if the venv cannot be built.
#   LEEWAY_VENV  where the venv lives (default: <repo>/.venv)
set -euo pipefail

PYMAVLINK_VERSION="2.4.50"

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${LEEWAY_VENV:-$root/.venv}"
python="$venv/bin/python"

ready() {
    [ -x "$python" ] && "$python" - "$PYMAVLINK_VERSION" <<'PY' 2>/dev/null
import sys
from importlib.metadata import version
import pymavlink.mavutil  # noqa: F401  (the module the tests use must import)
sys.exit(0 if version("pymavlink") == sys.argv[1] else 1)
PY
}

if ready; then
    echo "$python"
    exit 0
fi

exec 9>"$venv.lock"
flock -w 900 9 || { echo "pyenv.sh: timed out waiting for $venv.lock" >&2; exit 1; }

# Another process may have finished it while we waited.
if ready; then
    echo "$python"
    exit 0
fi

base="${PYTHON:-python3}"
command -v "$base" >/dev/null || { echo "pyenv.sh: $base not found" >&2; exit 1; }
echo "pyenv.sh: creating $venv with pymavlink==$PYMAVLINK_VERSION" >&2
"$base" -m venv --clear "$venv" >&2
"$python" -m pip install --disable-pip-version-check --quiet "pymavlink==$PYMAVLINK_VERSION" >&2

if ! ready; then
    echo "pyenv.sh: $venv was built but pymavlink $PYMAVLINK_VERSION does not import" >&2
    exit 1
fi
echo "$python"
