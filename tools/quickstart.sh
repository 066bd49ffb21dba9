#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, extracts the
# default data, and runs the main job on it. Usage: bash tools/quickstart.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash tools/install-deps.sh
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release -j "$(nproc)" --target nmd
nmd="$root/build/release/bin/nmd"
"$nmd" --help
