#!/usr/bin/env bash
# The robot runtime on the PandaBoard's architecture and distribution: Debian bookworm armhf
# under qemu-arm-static, installed as docs/deploy.md says (Debian's numpy, OpenCV, pyserial,
# scipy, pydot and lz4; a venv with --system-site-packages; the project's wheel and its
# pure-Python dependencies with --no-deps), then, inside it:
#
#   1. the robot-side tests (every test not marked `sim` or `render`);
#   2. `ballbot replay` of twin runs recorded here on the host, each of which must print
#      "identical": Fig. 8a's first 3 s (localization, planning, Stanley) and a ball boy's
#      first 16 s (ball detection, stereo and the trackers too: the ball, the players);
#   3. `ballbot robot check` against file-backed devices and the firmware emulator (run on the
#      host) on a pty (skipped, saying so, where this tree has no `ballbot robot check` yet).
#
# Usage: scripts/armhf_check.sh [--skip-tests] [PYTEST_ARGS...]   (also: make armhf-check;
# slow: 20-40 min; --skip-tests leaves out stage 1, the slowest).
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
run_tests=1
if [ "${1:-}" = "--skip-tests" ]; then run_tests=0; shift; fi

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
tests_rc=0
if [ "$run_tests" = 1 ]; then
    # The source tree's tests against its own package (cwd first on sys.path); the same code
    # as the wheel. Debian's pytest and hypothesis, from the root.
    set +e
    arm "$VENV/bin/python3" -m pytest -q -m "not sim and not render" -p no:cacheprovider \
        "$@" 2>&1 | tee "$OUT/tests.log"
    tests_rc=${PIPESTATUS[0]}
    set -e
    echo "armhf_check: tests exit $tests_rc after ${SECONDS}s"
else
    echo "armhf_check: SKIPPED (--skip-tests)"
fi

# replay_on_arm NAME SCENARIO SECONDS: record the scenario's first SECONDS of sim time here
# (a run cut short fails its criteria: no matter), replay it here and on armv7l; the two
# replays must print the same "identical" line. Sets replay_rc to 1 when they do not.
replay_on_arm() {
    local name=$1 started=$SECONDS rc
    sed -E "s/^duration_s = .*/duration_s = $3/" "$2" >"$OUT/$name.toml"
    MUJOCO_GL=${MUJOCO_GL:-egl} "$HOST_PYTHON" -m ballbot.cli sim run "$OUT/$name.toml" \
        --quiet --record "$OUT/$name.mcap" --report "$OUT/$name.json" || true
    "$HOST_PYTHON" -m ballbot.cli replay "$OUT/$name.mcap" | tee "$OUT/${name}_replay_host.txt"
    local hosted=$SECONDS
    set +e
    (cd /tmp && arm "$VENV/bin/python3" "$VENV/bin/ballbot" replay "$OUT/$name.mcap" \
        --report "$OUT/${name}_replay_armhf.json") | tee "$OUT/${name}_replay_armhf.txt"
    rc=${PIPESTATUS[0]}
    set -e
    local times="recorded and replayed here in $((hosted - started))s, on armv7l in"
    times="$times $((SECONDS - hosted))s"
    if [ "$rc" = 0 ] && cmp -s "$OUT/${name}_replay_host.txt" "$OUT/${name}_replay_armhf.txt"; then
        echo "armhf_check: $name replay identical on armv7l, the same line as on the host ($times)"
    else
        echo "armhf_check: $name replay on armv7l exit $rc ($times; host said:" \
            "$(cat "$OUT/${name}_replay_host.txt"))"
        replay_rc=1
    fi
}

stage "replay on armv7l of twin runs recorded on the host"
replay_rc=0
replay_on_arm fig8a_3s scenarios/track_fig8a.toml 3.0
replay_on_arm ball_boy_16s scenarios/ball_boy_single.toml 16.0

stage "ballbot robot check $ROBOT_CONFIG against the firmware emulator on a pty"
check_rc=0
if ! (cd /tmp && arm "$VENV/bin/python3" "$VENV/bin/ballbot" robot check --help) \
    >/dev/null 2>&1; then
    echo "armhf_check: SKIPPED: this tree has no \`ballbot robot check\` yet (rerun after it lands)"
elif [ ! -f "$ROBOT_CONFIG" ]; then
    echo "armhf_check: SKIPPED: no $ROBOT_CONFIG in this tree"
else
    # The emulator is the Arduino, not the board's code: it runs here. Under qemu its
    # os.openpty() fails (ENODEV: -L ROOT finds the root's /dev/ptmx, a node that cannot
    # open); the board's side opens the pty by its path, which is the host's (no such path in
    # the root).
    coproc EMULATOR { exec "$HOST_PYTHON" -m firmware_emulator --pty; }
    emulator_pid=$EMULATOR_PID  # bash unsets EMULATOR_PID once the coprocess has exited
    read -r -t 120 pty <&"${EMULATOR[0]}" || pty=""
    pty=${pty#*serving }  # "firmware_emulator: serving /dev/pts/N (protocol v1, ...)"
    pty=${pty%% *}
    set +e
    arm "$VENV/bin/python3" "$VENV/bin/ballbot" robot check "$ROBOT_CONFIG" --port "$pty" \
        2>&1 | tee "$OUT/robot_check.txt"
    check_rc=${PIPESTATUS[0]}
    set -e
    kill "$emulator_pid" 2>/dev/null || true
    wait "$emulator_pid" 2>/dev/null || true
fi

tests_said="exit $tests_rc"
[ "$run_tests" = 1 ] || tests_said="skipped"
stage "done: tests $tests_said, replay exit $replay_rc, robot check exit $check_rc"
echo "armhf_check: ${SECONDS}s in all" | tee "$OUT/time.txt"
[ "$tests_rc" = 0 ] && [ "$replay_rc" = 0 ] && [ "$check_rc" = 0 ]
