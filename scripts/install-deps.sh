#!/usr/bin/env bash
# Installs every build, test and tool dependency of pcso from Debian 12 packages.
# Safe to run repeatedly; needs root (or sudo).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libopenmesh-dev libtinygltf-dev nlohmann-json3-dev libtbb-dev
  libopenexr-dev openexr libopenimageio-dev openimageio-tools
  libcli11-dev libembree-dev libxxhash-dev libsquish-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox clang libclang-rt-14-dev
  python3-dev pybind11-dev python3-numpy python3-pytest python3-matplotlib
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
