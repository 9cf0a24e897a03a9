#!/usr/bin/env bash
# Install the system libraries for headless EGL rendering (Mesa llvmpipe on CPU runners; the
# NVIDIA driver brings its own EGL vendor library), with apt-get, and only those not installed.
# Quiet and non-interactive; uses sudo when not root. Exit status: apt-get's.
set -euo pipefail

packages=(libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0)

missing=()
for pkg in "${packages[@]}"; do
  if ! dpkg -s "$pkg" >/dev/null 2>&1; then
    missing+=("$pkg")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "apt-egl: already installed: ${packages[*]}"
  exit 0
fi

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  sudo_cmd=(sudo -n)
fi

echo "apt-egl: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
${sudo_cmd[@]+"${sudo_cmd[@]}"} apt-get update -qq
${sudo_cmd[@]+"${sudo_cmd[@]}"} env DEBIAN_FRONTEND=noninteractive \
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "apt-egl: done"
