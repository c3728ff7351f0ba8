#!/usr/bin/env bash
# ctest pyopenvdb.read_all: a default volume from the CLI, read whole by
# Debian's pyopenvdb (check_vdb_readall.py). Exit 77 (skip) without it.
set -euo pipefail
cli=$1 python=$2 dir=$3
here=$(dirname "$0")
"$python" -c 'import pyopenvdb' 2>/dev/null || { echo "pyopenvdb missing: skipped"; exit 77; }
rm -rf "$dir" && mkdir -p "$dir"
"$cli" synth sphere -q --density 2000 -o "$dir/sphere.ply"
"$cli" convert "$dir/sphere.ply" -q --resolution 64 -o "$dir/sphere.vdb"
"$cli" info "$dir/sphere.vdb" --json > "$dir/info.json"
"$python" "$here/check_vdb_readall.py" "$dir/sphere.vdb" "$dir/info.json"
