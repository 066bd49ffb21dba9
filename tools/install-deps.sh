#!/usr/bin/env bash
# Installs the Debian packages the project needs, only those that are missing.
# Runs as root (or through sudo when it is available).
set -euo pipefail
packages=(cmake g++ make libeigen3-dev catch2 libcxxopts-dev libspdlog-dev libstb-dev
          python3-torch python3-numpy xz-utils clang
          libopenmpi-dev openmpi-bin  # data-parallel nmd train (NMD_MPI, docs/distributed.md)
          libopenblas0-pthread)  # PyTorch (reference and benchmark only) at its real speed, not netlib BLAS
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: everything is installed"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
