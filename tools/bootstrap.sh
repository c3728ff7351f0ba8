#!/usr/bin/env bash
# One command on a fresh Debian machine: install what is missing, build, put
# the build on PATH and on Debian python3's path, and run the main job end to
# end on the bundled example (examples/plant.sh):
#   - `cloudsdf`: a symlink $CLOUDSDF_BINDIR/cloudsdf (default /usr/local/bin)
#     -> build/cloudsdf (Slurm jobs find it there: examples/slurm_preprocess.sbatch)
#   - `import cloudsdf` for /usr/bin/python3: a symlink in its site directory
#     for /usr/local (/usr/local/lib/python3.X/dist-packages) -> build/python/cloudsdf*.so
# Symlinks, so every rebuild (tools/check.sh) is what runs. A copy that stays
# put instead: `cmake --install build [--prefix P]` or the .deb
# (docs/packaging.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
bash tools/build.sh
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
link() {  # link TARGET LINK: a symlink, never over a file that is not one
  if [ -e "$2" ] && [ ! -L "$2" ]; then
    echo "bootstrap: $2 exists and is not a symlink: left alone (use $1)"
  else
    $SUDO mkdir -p "$(dirname "$2")"
    $SUDO ln -sfn "$1" "$2"
    echo "bootstrap: $2 -> $1"
  fi
}
link "$PWD/build/cloudsdf" "${CLOUDSDF_BINDIR:-/usr/local/bin}/cloudsdf"
module=$(ls build/python/cloudsdf*.so 2>/dev/null | head -1 || true)
if [ -n "$module" ] && [ -x /usr/bin/python3 ]; then
  site=${CLOUDSDF_PYTHONDIR:-$(/usr/bin/python3 -c 'import sys; print(f"/usr/local/lib/python{sys.version_info[0]}.{sys.version_info[1]}/dist-packages")')}
  link "$PWD/$module" "$site/$(basename "$module")"
  (cd / && PYTHONPATH="$site" /usr/bin/python3 -c 'import cloudsdf; print("bootstrap: python3 imports", cloudsdf.__file__)')
else
  echo "bootstrap: no Python module built (pybind11 missing?): skipped"
fi
bash examples/plant.sh
