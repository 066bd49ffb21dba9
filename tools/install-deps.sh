#!/usr/bin/env bash
# Installs the Debian packages the project needs, only those that are missing.
# Runs as root (or through sudo when it is available).
set -euo pipefail
packages=(cmake g++ make libeigen3-dev catch2 libcxxopts-dev libspdlog-dev libstb-dev
          python3-torch python3-numpy xz-utils clang
          libopenmpi-dev openmpi-bin  # data-parallel nmd train (NMD_MPI, docs/distributed.md)
          libopenblas0-pthread  # PyTorch (reference and benchmark only) at its real speed, not netlib BLAS
          chromium nodejs)      # nmd view: the page is bundled with node (esbuild) and tested in headless Chromium
# npm comes with some nodejs builds (NodeSource's) and conflicts with Debian's npm there.
command -v npm >/dev/null 2>&1 || packages+=(npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: every Debian package is installed"
else
  echo "install-deps: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -q
  $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
# The viewer's npm packages (three, esbuild), exactly as pinned by the lockfile,
# into tools/viewer/node_modules (git-ignored); again only when the lockfile changed.
viewer="$(cd "$(dirname "$0")" && pwd)/viewer"
if [ ! -f "$viewer/node_modules/.package-lock.json" ] ||
   [ "$viewer/package-lock.json" -nt "$viewer/node_modules/.package-lock.json" ]; then
  echo "install-deps: npm ci in $viewer"
  (cd "$viewer" && npm ci --no-audit --no-fund)
else
  echo "install-deps: the viewer's npm packages are installed"
fi
