#!/usr/bin/env bash
# Extracts the Bandai-Namco motion archives into the git-ignored folder data/ at
# the repo root. Idempotent: an archive whose folder is complete is skipped.
# Source folder: $1, else $NMD_DATA, else ../shared/data beside the checkout.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
src="${1:-${NMD_DATA:-$repo/../shared/data}}"
dest="$repo/data"

if [[ ! -d "$src" ]]; then
  echo "extract-data.sh: data folder '$src' not found (give it as \$1 or \$NMD_DATA)" >&2
  exit 1
fi
mkdir -p "$dest"
# One extraction at a time: tests running in parallel may all ask for the data;
# the others wait here and then find it extracted.
exec 9>"$dest/.extract.lock"
flock 9

for set in bandai-namco-1 bandai-namco-2; do
  archive="$src/$set.tar.xz"
  stamp="$dest/$set/.extracted"
  if [[ ! -f "$archive" ]]; then
    echo "extract-data.sh: $archive missing, skipping $set" >&2
    continue
  fi
  # The stamp records the archive's size and mtime, so a changed archive is
  # extracted again and an interrupted extraction (no stamp) is redone.
  id="$(stat -c '%s %Y' "$archive")"
  if [[ -f "$stamp" && "$(cat "$stamp")" == "$id" ]]; then
    echo "$set: already extracted in $dest/$set"
    continue
  fi
  echo "$set: extracting $archive into $dest"
  rm -rf "$dest/$set.partial"
  mkdir -p "$dest/$set.partial"
  tar -xJf "$archive" -C "$dest/$set.partial"
  rm -rf "$dest/$set"
  mv "$dest/$set.partial/$set" "$dest/$set"
  rmdir "$dest/$set.partial"
  echo "$id" > "$stamp"
  echo "$set: $(find "$dest/$set/data" -name '*.bvh' | wc -l) BVH files"
done
