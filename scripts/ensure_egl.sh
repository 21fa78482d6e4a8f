#!/usr/bin/env bash
# MuJoCo renders headless through EGL with Mesa's software rasterizer. Debian ships the pieces as
# libegl1 (the dispatcher), libegl-mesa0 (Mesa's EGL vendor) and libgl1-mesa-dri (swrast).
# Install them when missing; say what to do when this user cannot.
set -euo pipefail

missing=()
ldconfig -p | grep -q 'libEGL.so.1 ' || missing+=(libegl1)
ldconfig -p | grep -q 'libEGL_mesa.so.0 ' || missing+=(libegl-mesa0)
[ -n "$(ls /usr/lib/*/dri/swrast_dri.so /usr/lib/dri/swrast_dri.so 2>/dev/null)" ] || missing+=(libgl1-mesa-dri)
[ ${#missing[@]} -eq 0 ] && exit 0

echo "EGL/Mesa packages missing for offscreen rendering: ${missing[*]}" >&2
if [ "$(id -u)" -eq 0 ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
  sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install them with: sudo apt-get install ${missing[*]}" >&2
  exit 1
fi
