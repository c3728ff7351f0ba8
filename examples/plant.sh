#!/usr/bin/env bash
# The main job end to end on a bundled example, with no external data:
# a synthetic corn-like plant whose leaf area is known ->
#   synth -> convert (.vdb) -> sample (DeepSDF .npz) -> mesh (.ply) -> area.
# Outputs go to examples/out/ (or $OUT).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${CLOUDSDF:-$here/../build/cloudsdf}"
out="${OUT:-$here/out}"
mkdir -p "$out"

"$bin" synth plant -o "$out/plant.ply" --truth "$out/plant_truth.json" --leaves 8 --seed 0
# Convert with the defaults a scan gets: outlier filter on (10 neighbours,
# 3 standard deviations: nearly free on a clean cloud, docs/parameters.md).
"$bin" convert "$out/plant.ply" -o "$out/plant.vdb"
"$bin" info "$out/plant.vdb"
"$bin" sample "$out/plant.vdb" -o "$out/plant.npz" --seed 0
"$bin" mesh "$out/plant.vdb" -o "$out/plant_mesh.ply"
"$bin" area "$out/plant.vdb" --json > "$out/plant_area.json"
"$bin" render "$out/plant.vdb" -o "$out/plant_depth.png" --view 30,20

echo
echo "measured leaf area vs the truth of the synthetic plant:"
python3 - "$out/plant_area.json" "$out/plant_truth.json" <<'PY' || cat "$out/plant_area.json"
import json, sys
area = json.load(open(sys.argv[1]))
truth = json.load(open(sys.argv[2]))
t = truth.get("leaf_area") or truth.get("total_leaf_area")
m = area["leaf_area"]
print(f"  leaf area  measured {m:.5f}  truth {t:.5f}  error {100 * (m - t) / t:+.2f}%")
PY
echo "outputs in $out"
