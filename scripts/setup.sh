#!/usr/bin/env bash
# Installs everything avplug needs on Debian 12 (idempotent; root or sudo).
set -euo pipefail

PACKAGES=(
  g++ pkg-config
  liboctomap-dev          # occupancy octree
  libcgal-dev libgmp-dev libmpfr-dev libboost-dev   # exact Minkowski sums
  libopencv-imgproc-dev   # contours, morphology (core + imgproc only)
  libembree-dev           # ray queries and depth rendering
  python3 python3-venv    # the Python package's virtual environment (scripts/test-python.sh)
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "setup: installing ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "setup: native packages already installed" >&2
fi

if ! command -v cargo >/dev/null 2>&1; then
  [ -f "$HOME/.cargo/env" ] && . "$HOME/.cargo/env"
fi
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: no Rust toolchain; installing rustup (stable)" >&2
  curl -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal >&2
  . "$HOME/.cargo/env"
fi
echo "setup: $(cargo --version)" >&2
