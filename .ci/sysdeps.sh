#!/usr/bin/env bash
# Install the Debian packages that headless MuJoCo rendering needs, only where one is missing:
# EGL/OSMesa for offscreen frames; Xvfb, GLX and the X libraries GLFW loads for the
# render_mode="human" window test (tests/test_envs_render.py starts its own Xvfb).
set -euo pipefail
pkgs=(libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 libosmesa6
      xvfb libgl1 libglx-mesa0 libxrandr2 libxinerama1 libxcursor1 libxi6)
missing=()
for p in "${pkgs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then exit 0; fi
if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null 2>&1; then
  echo "sysdeps: missing ${missing[*]}; install them with apt-get (needs root). Rendering tests skip where no GL context can be made, human-window tests where Xvfb is missing." >&2
  exit 0
fi
echo "sysdeps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
