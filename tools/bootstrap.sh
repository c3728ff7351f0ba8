#!/usr/bin/env bash
# One command on a fresh Debian machine: install what is missing, build, put
# `cloudsdf` on PATH (a symlink in /usr/local/bin, or $CLOUDSDF_BINDIR), and
# run the main job end to end on the bundled example (examples/plant.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
bash tools/build.sh
bindir=${CLOUDSDF_BINDIR:-/usr/local/bin}
link=$bindir/cloudsdf
SUDO=""
[ -w "$bindir" ] || [ "$(id -u)" -eq 0 ] || SUDO="sudo"
if [ -e "$link" ] && [ ! -L "$link" ]; then
  echo "bootstrap: $link exists and is not a symlink: left alone (use $PWD/build/cloudsdf)"
else
  $SUDO mkdir -p "$bindir"
  $SUDO ln -sfn "$PWD/build/cloudsdf" "$link"
  echo "bootstrap: $link -> $PWD/build/cloudsdf"
fi
bash examples/plant.sh
