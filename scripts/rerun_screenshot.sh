#!/usr/bin/env bash
# Screenshot the demo's rerun recording as a person sees it: the web viewer in headless Chromium
# (docs/telemetry.md). Usage: scripts/rerun_screenshot.sh [FILE.rrd] [OUT.png] [WAIT_S]
# Defaults: out/demo/default.rrd (made by `make demo` when missing), docs/img/rerun_demo.png, 150.
# Installs what it needs when missing: Debian's chromium (apt-get, as root) and Playwright from
# PyPI in its own venv (out/shotvenv; it drives that chromium, no browser download). The viewer
# needs about a minute or two under the software rasterizer before it has drawn everything.
set -euo pipefail
cd "$(dirname "$0")/.."
RRD=${1:-out/demo/default.rrd}
PNG=${2:-docs/img/rerun_demo.png}
WAIT_S=${3:-150}
VENV=${VENV:-.venv}
SHOTVENV=${SHOTVENV:-out/shotvenv}

if [ ! -f "$RRD" ]; then
    make demo
fi
if ! command -v chromium >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
fi
if [ ! -x "$SHOTVENV/bin/python" ] || ! "$SHOTVENV/bin/python" -c "import playwright" 2>/dev/null; then
    python3 -m venv "$SHOTVENV"
    "$SHOTVENV/bin/python" -m pip install --quiet --disable-pip-version-check playwright
fi
# The screenshot script runs rerun from the project's venv (the viz extra).
PATH="$PWD/$VENV/bin:$PATH" "$SHOTVENV/bin/python" scripts/rerun_screenshot.py "$RRD" "$PNG" \
    --wait-s "$WAIT_S"
