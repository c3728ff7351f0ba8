#!/usr/bin/env bash
# Runs a fixed set of cloudsdf commands and prints the SHA-256 of every file
# and report they produce, one "hash  name" line each. A refactor that must
# not change behaviour (issue 13) compares the lists of two binaries:
#
#   bash tools/output_hashes.sh old/cloudsdf > before.txt
#   bash tools/output_hashes.sh build/cloudsdf > after.txt
#   diff before.txt after.txt && echo same bytes
#
# Every input is made here (synth, seeded), so nothing outside the project is
# needed; about a minute on 2 cores. Reports that hold timings or paths are
# filtered of them before hashing (info's file name, run times, the work
# folder's path). OUTPUT_HASHES_KEEP=DIR keeps the outputs there, to look
# into a difference (tools/compare_volumes.py compares two folders' grids).
set -euo pipefail
BIN=$(realpath "${1:-build/cloudsdf}")
WORK=$(mktemp -d)
trap 'if [ -n "${OUTPUT_HASHES_KEEP:-}" ]; then rm -rf "$OUTPUT_HASHES_KEEP"; mkdir -p "$(dirname "$OUTPUT_HASHES_KEEP")"; mv "$WORK" "$OUTPUT_HASHES_KEEP"; else rm -rf "$WORK"; fi' EXIT
cd "$WORK"
run() { "$BIN" "$@" -q >/dev/null 2>stderr.txt || { cat stderr.txt >&2; echo "failed: $*" >&2; exit 1; }; }
report() { "$BIN" "$@" 2>/dev/null; }

# Inputs: a plant (thin leaves), a closed sphere and torus, an open disk.
run synth plant -o plant.ply --truth plant_truth.json --density 20000 --seed 3
run synth sphere -o sphere.ply --truth sphere_truth.json --density 4000 --seed 1
run synth torus -o torus.ply --density 6000 --noise 0.003 --seed 2
run synth disk -o disk.ply --density 8000 --seed 4
run synth box -o box.ply --density 3000 --seed 5

# Volumes: the defaults and each option family.
run convert plant.ply -o plant.vdb --resolution 128
run convert sphere.ply -o sphere.vdb --resolution 128
run convert sphere.ply -o sphere_hpr.vdb --resolution 128 --sign hpr
run convert torus.ply -o torus.vdb --resolution 96 --distance point --eps 0.01
run convert disk.ply -o disk.vdb --resolution 128 --no-filter --gamma-sign 0.5 --gamma-surface 2
run convert box.ply -o box.vdb --resolution 64 --views 20 --band 0.2 --filter-neighbors 8 --filter-stddev 2
run convert box.ply -o box_pointgrids.vdb --resolution 64 --point-data-grids
run convert plant.ply -o plant_t1.vdb --resolution 128 --threads 1

# Everything downstream of a volume.
for v in plant sphere sphere_hpr torus disk box box_pointgrids; do
  report info "$v.vdb" --json | grep -v '"file"' > "$v.info.json"
  report area "$v.vdb" --json > "$v.area.json"
done
report area plant.vdb --json --compare > plant.area_compare.json
report area plant.vdb --json --method levelset --leaf-method medial > plant.area_levelset.json
report area sphere.vdb --json --leaf-method steiner > sphere.area_steiner.json
run sample plant.vdb -o plant.npz --count 50000 --normalization plant_norm.npz --surface plant_surface.ply --surface-count 3000 --seed 7
run sample sphere.vdb -o sphere_rot.npz --count 20000 --rotations 3 --seed 1
run mesh plant.vdb -o plant.obj
run mesh sphere.vdb -o sphere_mesh.ply --normalized
run mesh torus.vdb -o torus.off --iso 0.01 --adaptivity 0.2
run mesh box.vdb -o box.stl
run render plant.vdb -o plant.png --size 96
run render torus.vdb -o torus.png --size 80 --view 10,60 --splat 2

# Studies: the paper's evaluation on a mesh made above, preprocess on a folder.
run eval sphere_mesh.ply --densities 100 300 --eps 0 0.02 --distance point plane --csv eval.csv --plot eval.png --chamfer-resolution 48 --seed 2
report eval sphere_mesh.ply --densities 100 --eps 0.02 --json --chamfer-resolution 48 > eval.json
mkdir -p src/cls
cp plant.ply src/cls/a.ply; cp torus.ply src/cls/b.ply
echo '{"ds": {"cls": ["a", "b"]}}' > split.json
run preprocess --source src --split split.json --data-dir data --resolution 96 --count 20000 --surface-count 2000 --rotations 2 --write-split split_out.json

cut -d, -f1-11 eval.csv > eval.csv.tmp && mv eval.csv.tmp eval.csv   # drop the seconds column
for f in $(find . -type f ! -name stderr.txt ! -path './src/*' | sort); do
  case "$f" in *.json)
    sed -i -E -e 's/"(seconds|time|elapsed)[a-z_]*": *[0-9.eE+-]+,?//g' -e "s#$WORK#WORK#g" "$f";;
  esac
  printf '%s  %s\n' "$(sha256sum < "$f" | cut -c1-64)" "${f#./}"
done
