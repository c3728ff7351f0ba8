#!/usr/bin/env python3
"""Leaf area of synthetic plants through the whole pipeline, against truth.

For each configuration: `cloudsdf synth plant` (with --truth), `cloudsdf
convert`, `cloudsdf area --json`; compares the one-sided leaf area (the
default points estimator, medial and Steiner) with the truth and prints a Markdown table (the one in
docs/area.md) plus the worst case. Configurations vary one factor at a time
around a baseline, at each resolution.

usage: plant_area_study.py CLOUDSDF WORKDIR [--resolutions 256 512]
       [--convert-args "..."] [--quick] [--json results.json]
"""
import argparse
import json
import os
import shlex
import subprocess
import sys
import time

BASE = {"noise": 0.002, "density": 1e5, "leaves": 8, "seed": 0}
VARIATIONS = [
    {},
    {"noise": 0.0}, {"noise": 0.001}, {"noise": 0.004},
    {"density": 2e4}, {"density": 5e4}, {"density": 2e5},
    {"leaves": 4}, {"leaves": 12},
    {"seed": 1}, {"seed": 2},
]
QUICK = [{}, {"noise": 0.0}, {"density": 2e4}, {"leaves": 12}]


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stderr}")
    return r.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cloudsdf")
    ap.add_argument("workdir")
    ap.add_argument("--resolutions", type=int, nargs="+", default=[256, 512])
    ap.add_argument("--convert-args", default="",
                    help="extra convert options (default: none, the convert defaults)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json")
    a = ap.parse_args()
    os.makedirs(a.workdir, exist_ok=True)
    rows = []
    for var in (QUICK if a.quick else VARIATIONS):
        cfg = dict(BASE, **var)
        tag = "n{noise}_d{density:g}_l{leaves}_s{seed}".format(**cfg)
        ply = os.path.join(a.workdir, tag + ".ply")
        truth_path = os.path.join(a.workdir, tag + ".json")
        run([a.cloudsdf, "synth", "plant", "-o", ply, "--truth", truth_path, "-q",
             "--noise", str(cfg["noise"]), "--density", str(cfg["density"]),
             "--leaves", str(cfg["leaves"]), "--seed", str(cfg["seed"])])
        truth = json.load(open(truth_path))
        for res in a.resolutions:
            vdb = os.path.join(a.workdir, f"{tag}_{res}.vdb")
            t0 = time.time()
            run([a.cloudsdf, "convert", ply, "-o", vdb, "--resolution", str(res), "-q"]
                + shlex.split(a.convert_args))
            t1 = time.time()
            m = json.loads(run([a.cloudsdf, "area", vdb, "--json", "-q", "--compare", "--max-components", "5"]))
            t2 = time.time()
            row = dict(cfg, resolution=res, points=truth["points"], truth=truth["leaf_area"],
                       leaf=m["leaf_area"], method=m["leaf_method"],
                       medial=m["leaf_area_medial"], steiner=m["leaf_area_steiner"],
                       thick=m["thick_area"], stalk=truth["stalk_area"],
                       components=m["component_count"], convert_s=t1 - t0, area_s=t2 - t1)
            row["leaf_err"] = 100 * (row["leaf"] / row["truth"] - 1)
            row["medial_err"] = 100 * (row["medial"] / row["truth"] - 1)
            row["steiner_err"] = 100 * (row["steiner"] / row["truth"] - 1)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    print("| noise | density | leaves | seed | res | points | truth | leaf_area | err | medial | err | Steiner | err |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print("| {noise:g} | {density:g} | {leaves} | {seed} | {resolution} | {points} | {truth:.4f} | "
              "{leaf:.4f} | {leaf_err:+.2f}% | {medial:.4f} | {medial_err:+.2f}% | {steiner:.4f} | "
              "{steiner_err:+.2f}% |".format(**r))
    worst_l = max(rows, key=lambda r: abs(r["leaf_err"]))
    print("\nworst leaf_area ({method}): {leaf_err:+.2f}% (noise {noise:g}, density {density:g}, leaves {leaves}, "
          "seed {seed}, {resolution})".format(**worst_l))
    worst = max(rows, key=lambda r: abs(r["medial_err"]))
    print("worst medial: {medial_err:+.2f}% (noise {noise:g}, density {density:g}, leaves {leaves}, "
          "seed {seed}, {resolution})".format(**worst))
    worst_s = max(rows, key=lambda r: abs(r["steiner_err"]))
    print("worst Steiner: {steiner_err:+.2f}% (noise {noise:g}, density {density:g}, leaves {leaves}, "
          "seed {seed}, {resolution})".format(**worst_s))
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
