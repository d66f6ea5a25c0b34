#!/usr/bin/env bash
# Make (once) the Python virtual environment the ground-station tests use, with pymavlink and
# the other packages pinned and the repository's ground-station tool (`gcs/`, package
# leeway_gcs, command `leeway-gcs`, MAVProxy module `leeway`) and campaign driver (`campaign/`,
# package leeway_campaign, command `leeway-eval-ray`) installed editable, and print its
# python's path on stdout. Idempotent and quick when the venv is already right (one python
# start that checks every pin); safe to call from several test processes at once (flock).
# A venv that is missing a pin is completed in place, not rebuilt. Fails loudly, with pip's
# output on stderr, if the venv cannot be built.
#   LEEWAY_VENV  where the venv lives (default: <repo>/.venv)
set -euo pipefail

# Pinned versions (pip's `name==version`). MAVProxy is installed without its dependencies:
# its wheel asks for vtk, opencv and more for modules we never load; what `mavproxy.py` and
# the modules the tests load import is pymavlink and pyserial, pinned here. rasterio and pyproj
# (wheels with GDAL and PROJ inside) write and read the rasters of the GDAL cross-check
# (tests/dem/test_gdal.py). ray (with grpcio, its `client` extra, for ray://HOST:PORT) runs the
# campaign test (tests/campaign).
PINS=(
    "pymavlink==2.4.50"
    "numpy==2.4.6"
    "matplotlib==3.11.2"
    "pytest==9.2.0"
    "pyserial==3.5"
    "setuptools==84.2.1"
    "rasterio==1.4.4"
    "pyproj==3.7.2"
    "ray==2.60.0"
    "grpcio==1.86.1"
)
NODEPS_PINS=("MAVProxy==1.8.75")

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${LEEWAY_VENV:-$root/.venv}"
python="$venv/bin/python"

ready() {
    [ -x "$python" ] && "$python" - "$root/gcs" "$root/campaign" "${PINS[@]}" "${NODEPS_PINS[@]}" <<'PY' 2>/dev/null
import os, sys
from importlib.metadata import version
import pymavlink.mavutil  # noqa: F401  (the module the tests use must import)
for pin in sys.argv[3:]:
    name, want = pin.split("==")
    if version(name) != want:
        sys.exit(1)
import leeway_gcs  # the tool, installed editable from this checkout
if not os.path.realpath(leeway_gcs.__file__).startswith(os.path.realpath(sys.argv[1]) + os.sep):
    sys.exit(1)
if not os.path.exists(os.path.join(os.path.dirname(sys.executable), "leeway-gcs")):
    sys.exit(1)
import leeway_campaign  # the campaign driver, editable from this checkout
if not os.path.realpath(leeway_campaign.__file__).startswith(os.path.realpath(sys.argv[2]) + os.sep):
    sys.exit(1)
if not os.path.exists(os.path.join(os.path.dirname(sys.executable), "leeway-eval-ray")):
    sys.exit(1)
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
if ! "$python" -c 'import sys' 2>/dev/null; then
    echo "pyenv.sh: creating $venv" >&2
    "$base" -m venv --clear "$venv" >&2
fi
pip=("$python" -m pip install --disable-pip-version-check --quiet)
echo "pyenv.sh: installing ${PINS[*]} ${NODEPS_PINS[*]}, gcs/ and campaign/ into $venv" >&2
"${pip[@]}" "${PINS[@]}" >&2
"${pip[@]}" --no-deps "${NODEPS_PINS[@]}" >&2
# The tool itself: editable, no dependency resolution (the pins above are its dependencies),
# no build isolation (the pinned setuptools above builds it).
"${pip[@]}" --no-deps --no-build-isolation -e "$root/gcs" >&2
"${pip[@]}" --no-deps --no-build-isolation -e "$root/campaign" >&2

if ! ready; then
    echo "pyenv.sh: $venv was built but a pin, leeway_gcs or leeway_campaign does not import" >&2
    exit 1
fi
echo "$python"
