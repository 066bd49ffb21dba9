#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, extracts the
# default data (Bandai-Namco set 2, from ../shared/data or $NMD_DATA), and runs
# the main job: style transfer of heterogeneous pairs with the shipped model,
# writing BVH files to out/demo/, and out/demo/index.html, a page per pair that
# plays content, style and result side by side (docs/viewer.md).
# Usage: bash tools/quickstart.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash tools/install-deps.sh
echo "== build"
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release -j "$(nproc)" --target nmd
nmd="$root/build/release/bin/nmd"
echo "== data"
bash tools/extract-data.sh
model="$root/docs/models/nmd-bandai2.safetensors"
if [ ! -f "$model" ]; then
  echo "quickstart: the shipped model $model is missing" >&2
  exit 1
fi
echo "== transfer (content clip performed in the style clip's style), and the viewer pages"
"$nmd" transfer --model "$model" --pairs docs/models/demo-pairs.csv --out-dir out/demo
echo "== done: the stylised clips are in out/demo/ (open them in Blender: File > Import > BVH);"
echo "   open out/demo/index.html in a browser to watch them beside their content and style clips"
