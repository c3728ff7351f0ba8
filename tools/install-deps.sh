#!/usr/bin/env bash
# Installs what cloudsdf needs from Debian's packages, skipping what is there.
set -euo pipefail
packages=(build-essential cmake ninja-build pkg-config
          libopenvdb-dev libtbb-dev libeigen3-dev libqhull-dev libopenmesh-dev libpcl-dev
          libcli11-dev libzip-dev zlib1g-dev libpng-dev nlohmann-json3-dev libnanoflann-dev
          libgtest-dev libblosc-dev libxxhash-dev
          clang-14 libfuzzer-14-dev libclang-rt-14-dev
          python3 python3-numpy python3-openvdb python3-open3d
          python3-dev pybind11-dev python3-pybind11 python3-pytest dpkg-dev)
[ "${CLOUDSDF_WITH_SLURM:-0}" = 1 ] && packages+=(slurm-wlm munge)  # tests/slurm: a real Slurm
[ "${CLOUDSDF_WITH_BLENDER:-0}" = 1 ] && packages+=(blender)        # the blender.import test
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: everything is installed"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
