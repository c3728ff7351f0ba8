#!/usr/bin/env bash
# Configures and builds cloudsdf in build/ (Release). Two parallel jobs by
# default: PCL and OpenVDB headers are heavy, and the reference machine has
# 2 cores and 24 GiB.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "${JOBS:-2}"
