#!/usr/bin/env bash
# The robot side's tests against Debian bookworm's library versions, on this machine's CPU: a
# venv (.venv-bookworm) pinned by deploy/bookworm-constraints.txt (numpy 1.24, OpenCV 4.6,
# Debian's pytest and hypothesis), without the sim extra, running every test not marked
# `sim` or `render` (tests/conftest.py skips the twin's without MuJoCo).
#
# Usage: scripts/bookworm_check.sh [PYTEST_ARGS...]   (also: make bookworm-check)
# The venv is rebuilt when the constraints file or pyproject.toml changes.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
VENV=${BOOKWORM_VENV:-.venv-bookworm}
CONSTRAINTS=deploy/bookworm-constraints.txt
STAMP="$VENV/.installed"
# What the robot imports (from Debian there) and the tests' tools, resolved under the pins.
PINNED="numpy opencv-python-headless scipy pyserial tomli-w pydot lz4 pytest hypothesis pytest-xdist"
# Pure Python, installed --no-deps as on the robot: filterpy would pull matplotlib, mcap
# zstandard, neither of which the robot has.
NO_DEPS="filterpy py-trees mcap"

"$PYTHON" -c 'import sys; assert sys.version_info[:2] == (3, 11), sys.version' \
    || { echo "bookworm_check: needs Python 3.11 (bookworm's), got $("$PYTHON" -V)" >&2; exit 2; }

if [ ! -f "$STAMP" ] || [ "$CONSTRAINTS" -nt "$STAMP" ] || [ pyproject.toml -nt "$STAMP" ]; then
    rm -rf "$VENV"
    "$PYTHON" -m venv "$VENV"
    pip=("$VENV/bin/python" -m pip install --quiet --disable-pip-version-check)
    # shellcheck disable=SC2086
    "${pip[@]}" -c "$CONSTRAINTS" --only-binary numpy,opencv-python-headless,scipy,lz4 $PINNED
    # shellcheck disable=SC2086
    "${pip[@]}" -c "$CONSTRAINTS" --no-deps $NO_DEPS
    # The project itself, robot side only (no extras); tests/test_dependency_floors.py checks
    # that its floors admit every pin.
    "${pip[@]}" --no-deps -e .
    touch "$STAMP"
fi

"$VENV/bin/python" - <<'EOF'
import cv2, numpy, scipy
print(f"bookworm_check: numpy {numpy.__version__}, OpenCV {cv2.__version__}, "
      f"scipy {scipy.__version__}")
EOF
exec "$VENV/bin/python" -m pytest -q -m "not sim and not render" -p no:cacheprovider "$@"
