#!/usr/bin/env bash
# Make sure the headless GL stack (EGL + Mesa, llvmpipe without a GPU) is present.
# Installs it with apt-get when missing and we are root; otherwise says what to install.
set -euo pipefail
PKGS="libegl1 libegl-mesa0 libgl1-mesa-dri"
have() {
  local libs
  libs=$( (ldconfig -p 2>/dev/null || /sbin/ldconfig -p 2>/dev/null) || true)
  # the loader cache, or the files themselves where ldconfig is not on PATH
  { [[ "$libs" == *"libEGL.so.1"* ]] || compgen -G "/usr/lib/*/libEGL.so.1" >/dev/null; } &&
  { [[ "$libs" == *"libEGL_mesa.so.0"* ]] || compgen -G "/usr/lib/*/libEGL_mesa.so.0" >/dev/null; } &&
  { compgen -G "/usr/lib/*/dri/swrast_dri.so" >/dev/null || compgen -G "/usr/lib/dri/swrast_dri.so" >/dev/null ||
    compgen -G "/usr/lib/*/dri/libdril_dri.so" >/dev/null; }
}
if have; then exit 0; fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing the EGL stack: $PKGS"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq $PKGS >/dev/null
  have && exit 0
fi
echo "error: the headless GL stack (EGL with Mesa) is missing." >&2
echo "  Debian/Ubuntu: sudo apt-get install $PKGS" >&2
exit 1
