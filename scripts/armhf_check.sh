#!/usr/bin/env bash
# The robot runtime on the PandaBoard's architecture and distribution: Debian bookworm armhf
# under qemu-arm-static, installed as docs/deploy.md says (Debian's numpy, OpenCV, pyserial,
# scipy, pydot and lz4; a venv with --system-site-packages; the project's wheel and its
# pure-Python dependencies with --no-deps), then, inside it:
#
#   1. the robot-side tests (every test not marked `sim` or `render`);
#   2. `ballbot replay` of a twin run recorded here on the host (must print "identical");
#   3. `ballbot robot check` against file-backed devices and the firmware emulator on a pty
#      (skipped, saying so, where this tree has no `ballbot robot check` yet).
#
# Usage: scripts/armhf_check.sh [PYTEST_ARGS...]   (also: make armhf-check; slow: 20-40 min)
# The root is built once and cached (BALLBOT_ARMHF_ROOT, default ~/.cache/ballbot/armhf-bookworm;
# remove it to rebuild). No binfmt_misc here, so no chroot: every armhf program is started as
# `qemu-arm-static -L ROOT PROGRAM` (../shared/PLATFORM.md). Output and timings go to out/armhf/.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD

ROOT=${BALLBOT_ARMHF_ROOT:-${XDG_CACHE_HOME:-$HOME/.cache}/ballbot/armhf-bookworm}
HOST_PYTHON=${HOST_PYTHON:-.venv/bin/python}  # the host's venv with the sim extra (make setup)
OUT=$REPO/out/armhf
VENV=$ROOT/opt/ballbot/venv
CONSTRAINTS=deploy/bookworm-constraints.txt
ROBOT_CONFIG=deploy/examples/robot_files.toml
SECONDS=0

stage() { printf '\n== armhf_check [%4ds] %s\n' "$SECONDS" "$*"; }
arm() { qemu-arm-static -L "$ROOT" "$@"; }
pin() { grep -E "^$1==" "$CONSTRAINTS" | cut -d'#' -f1 | tr -d ' '; }

[ -x "$HOST_PYTHON" ] || { echo "armhf_check: needs $HOST_PYTHON (run make setup)" >&2; exit 2; }
rm -rf "$OUT" && mkdir -p "$OUT/wheels"

stage "bookworm armhf root at $ROOT"
scripts/armhf_root.sh "$ROOT"

stage "wheels: the project and its pure-Python dependencies (pinned in $CONSTRAINTS)"
"$HOST_PYTHON" -m pip wheel --quiet --disable-pip-version-check --no-deps -w "$OUT/wheels" \
    . "$(pin filterpy)" "$(pin py-trees)" "$(pin mcap)" "$(pin tomli-w)"
ls "$OUT/wheels"

stage "venv --system-site-packages, pip install --no-deps (as docs/deploy.md)"
rm -rf "$ROOT/opt/ballbot"
# --without-pip: Debian's pip (python3-pip) is on the system site, and ensurepip under
# emulation takes minutes.
arm "$ROOT/usr/bin/python3" -m venv --system-site-packages --without-pip "$VENV"
arm "$VENV/bin/python3" -m pip install --quiet --disable-pip-version-check --no-deps \
    --no-index "$OUT"/wheels/*.whl
(cd /tmp && arm "$VENV/bin/python3" -c 'import platform, numpy, cv2, scipy, serial, ballbot
print("armhf_check:", platform.machine(), "Python", platform.python_version(), "numpy",
      numpy.__version__, "OpenCV", cv2.__version__, "scipy", scipy.__version__,
      "pyserial", serial.__version__, "ballbot from", ballbot.__file__)')

stage "robot-side tests (not sim, not render) on armv7l"
# The source tree's tests against its own package (cwd first on sys.path); the same code as
# the wheel. Debian's pytest and hypothesis, from the root.
set +e
arm "$VENV/bin/python3" -m pytest -q -m "not sim and not render" -p no:cacheprovider \
    "$@" 2>&1 | tee "$OUT/tests.log"
tests_rc=${PIPESTATUS[0]}
set -e
echo "armhf_check: tests exit $tests_rc after ${SECONDS}s"

stage "replay on armv7l of a twin run recorded on the host"
sed 's/^duration_s = 16.0/duration_s = 3.0/' scenarios/track_fig8a.toml >"$OUT/fig8a_3s.toml"
MUJOCO_GL=${MUJOCO_GL:-egl} "$HOST_PYTHON" -m ballbot.cli sim run "$OUT/fig8a_3s.toml" \
    --quiet --record "$OUT/fig8a_3s.mcap" --report "$OUT/fig8a_3s.json" || true
"$HOST_PYTHON" -m ballbot.cli replay "$OUT/fig8a_3s.mcap" | tee "$OUT/replay_host.txt"
set +e
(cd /tmp && arm "$VENV/bin/python3" "$VENV/bin/ballbot" replay "$OUT/fig8a_3s.mcap" \
    --report "$OUT/replay_armhf.json") | tee "$OUT/replay_armhf.txt"
replay_rc=${PIPESTATUS[0]}
set -e
if [ "$replay_rc" = 0 ] && cmp -s "$OUT/replay_host.txt" "$OUT/replay_armhf.txt"; then
    echo "armhf_check: replay identical on armv7l, the same line as on the host"
else
    echo "armhf_check: replay on armv7l exit $replay_rc (host said: $(cat "$OUT/replay_host.txt"))"
    [ "$replay_rc" != 0 ] || replay_rc=1
fi

stage "ballbot robot check $ROBOT_CONFIG against the firmware emulator on a pty"
check_rc=0
if ! (cd /tmp && arm "$VENV/bin/python3" "$VENV/bin/ballbot" robot check --help) \
    >/dev/null 2>&1; then
    echo "armhf_check: SKIPPED: this tree has no \`ballbot robot check\` yet (rerun after it lands)"
elif [ ! -f "$ROBOT_CONFIG" ]; then
    echo "armhf_check: SKIPPED: no $ROBOT_CONFIG in this tree"
else
    coproc EMULATOR { exec qemu-arm-static -L "$ROOT" "$VENV/bin/python3" -m firmware_emulator --pty; }
    read -r -t 120 pty <&"${EMULATOR[0]}" || pty=""
    pty=${pty#*serving }  # "firmware_emulator: serving /dev/pts/N (protocol v1, ...)"
    pty=${pty%% *}
    set +e
    arm "$VENV/bin/python3" "$VENV/bin/ballbot" robot check "$ROBOT_CONFIG" --port "$pty" \
        2>&1 | tee "$OUT/robot_check.txt"
    check_rc=${PIPESTATUS[0]}
    set -e
    kill "$EMULATOR_PID" 2>/dev/null || true
    wait "$EMULATOR_PID" 2>/dev/null || true
fi

stage "done: tests exit $tests_rc, replay exit $replay_rc, robot check exit $check_rc"
echo "armhf_check: ${SECONDS}s in all" | tee "$OUT/time.txt"
[ "$tests_rc" = 0 ] && [ "$replay_rc" = 0 ] && [ "$check_rc" = 0 ]
