#!/usr/bin/env bash
# Build (once) and cache a Debian bookworm armhf root: the PandaBoard's distribution, with the
# packages docs/deploy.md installs on the robot plus pytest and hypothesis for the tests.
#
# Usage: scripts/armhf_root.sh ROOT
#
# These machines have no binfmt_misc, so debootstrap's second stage (which runs armhf binaries
# in a chroot) cannot run. The first stage downloads every package; each .deb is then unpacked
# with dpkg-deb -x, and the links dpkg's maintainer scripts would have made (the BLAS/LAPACK
# alternatives) are made by hand. armhf programs then run as `qemu-arm-static -L ROOT PROGRAM`
# (../shared/PLATFORM.md). A finished root carries ROOT/.ballbot-root-complete and is reused.
set -euo pipefail

ROOT=${1:?usage: scripts/armhf_root.sh ROOT}
SUITE=bookworm
# The robot's runtime (docs/deploy.md) and what the tests need besides it.
RUNTIME_PACKAGES="python3,python3-venv,python3-pip,python3-numpy,python3-opencv,python3-serial"
RUNTIME_PACKAGES="$RUNTIME_PACKAGES,python3-scipy,python3-pydot,python3-lz4"
TEST_PACKAGES="python3-pytest,python3-hypothesis"
STAMP="$ROOT/.ballbot-root-complete"

mirror() {
    # The machine's own Debian mirror (active deb822 or one-line sources), else deb.debian.org.
    local found
    found=$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.sources \
        /etc/apt/sources.list.d/*.list 2>/dev/null \
        | grep -E '^(URIs:|deb )' | grep -oE 'https?://[^ ]+/debian/?$|https?://[^ ]+/debian/? ' \
        | head -n1 | tr -d ' ' || true)
    echo "${found:-http://deb.debian.org/debian}"
}

need_tools() {
    local missing=""
    command -v debootstrap >/dev/null || missing="$missing debootstrap"
    command -v qemu-arm-static >/dev/null || missing="$missing qemu-user-static"
    command -v dpkg-deb >/dev/null || missing="$missing dpkg"
    [ -z "$missing" ] && return 0
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        # shellcheck disable=SC2086
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $missing \
            >/dev/null || { apt-get update >/dev/null && DEBIAN_FRONTEND=noninteractive \
            apt-get install -y --no-install-recommends $missing >/dev/null; }
    else
        echo "armhf_root: needs$missing (Debian packages): apt-get install$missing" >&2
        exit 2
    fi
}

if [ -f "$STAMP" ]; then
    echo "armhf_root: reusing $ROOT (remove it to rebuild)"
    exit 0
fi
need_tools
rm -rf "$ROOT"
mkdir -p "$(dirname "$ROOT")"
MIRROR=$(mirror)
echo "armhf_root: debootstrap --foreign $SUITE armhf into $ROOT from $MIRROR"
debootstrap --foreign --arch=armhf --variant=minbase \
    --include="$RUNTIME_PACKAGES,$TEST_PACKAGES" "$SUITE" "$ROOT" "$MIRROR" >"$ROOT.log" 2>&1 \
    || { tail -n 20 "$ROOT.log" >&2; exit 1; }
echo "armhf_root: unpacking $(find "$ROOT/var/cache/apt/archives" -name '*.deb' | wc -l) packages"
find "$ROOT/var/cache/apt/archives" -name '*.deb' -print0 | xargs -0 -I{} dpkg-deb -x {} "$ROOT"
# dpkg's alternatives for the reference BLAS/LAPACK, relative so they resolve under -L ROOT.
LIBDIR="$ROOT/usr/lib/arm-linux-gnueabihf"
for lib in libblas.so.3 liblapack.so.3; do
    base=${lib%%.so.3}
    [ -e "$LIBDIR/$lib" ] || ln -sf "${base#lib}/$lib" "$LIBDIR/$lib"
done
qemu-arm-static -L "$ROOT" "$ROOT/usr/bin/python3" -c "import numpy, cv2, scipy, serial, lz4" \
    || { echo "armhf_root: the root's Python cannot import its runtime" >&2; exit 1; }
rm -f "$ROOT"/var/cache/apt/archives/*.deb
touch "$STAMP"
echo "armhf_root: ready ($(du -sh "$ROOT" | cut -f1))"
