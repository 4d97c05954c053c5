#!/usr/bin/env bash
# Unpacks ../shared/data into DEST with its own verified unpack.sh; says so and succeeds when the data is absent.
set -euo pipefail
dest=${1:-build/data}
src=${EGO4O_DATA:-../shared/data}
if [ ! -x "$src/unpack.sh" ]; then
  echo "unpack-data: $src not found; tests that need the shared data will skip"
  exit 0
fi
"$src/unpack.sh" "$dest" >/dev/null
