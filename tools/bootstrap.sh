#!/usr/bin/env bash
# One command on a fresh Debian machine: install what is missing, build, and
# run the main job end to end on the bundled example (examples/plant.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
bash tools/build.sh
bash examples/plant.sh
