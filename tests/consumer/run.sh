#!/usr/bin/env bash
# ctest package.consumer: `cmake --install` the build into a fresh prefix,
# check what it holds, then configure, build and run tests/consumer against
# it (find_package(cloudsdf)), and import the installed Python module.
# usage: run.sh BUILD_DIR WORK_DIR [PYTHON]
set -euo pipefail
build=$1 work=$2 python=${3:-}
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work" && mkdir -p "$work"
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >"$work/install.log"
fail() { echo "FAIL: $*" >&2; exit 1; }
for f in bin/cloudsdf include/cloudsdf/volume.h include/cloudsdf/report.h; do
  [ -e "$prefix/$f" ] || fail "not installed: $f"
done
config=$(find "$prefix" -name cloudsdfConfig.cmake | head -1)
[ -n "$config" ] || fail "no cloudsdfConfig.cmake"
cmakedir=$(dirname "$config")
for f in cloudsdfConfigVersion.cmake cloudsdfTargets.cmake; do
  [ -e "$cmakedir/$f" ] || fail "not installed: $f"
done
find "$prefix" -name 'libcloudsdf.so*' | grep -q . || fail "no libcloudsdf.so"
"$prefix/bin/cloudsdf" --version | grep -q "cloudsdf " || fail "installed cloudsdf --version"
# PCL stays private: no public header includes it, the package does not look for it
! grep -rlE "#include *[<\"](pcl/|vtk|boost/)" "$prefix/include/cloudsdf" || fail "a public header includes PCL"
# (cloudsdfTargets-<config>.cmake lists the private shared libraries as
# IMPORTED_LINK_DEPENDENT_LIBRARIES, for the linker's -rpath-link only)
! grep -qi "pcl" "$cmakedir/cloudsdfConfig.cmake" "$cmakedir/cloudsdfTargets.cmake" || fail "the package names PCL"
echo "installed: $(cd "$prefix" && find . -type f | sort | tr '\n' ' ')"

generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
cmake -S "$here" -B "$work/build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" >"$work/configure.log" || { cat "$work/configure.log"; fail "configure"; }
cmake --build "$work/build" >"$work/build.log" 2>&1 || { cat "$work/build.log"; fail "build"; }
"$work/build/consumer" "$work/sphere.vdb"

if [ -n "$python" ]; then
  module=$(find "$prefix/lib" -name 'cloudsdf*.so' -path '*dist-packages*' | head -1)
  if [ -n "$module" ]; then
    PYTHONPATH=$(dirname "$module") "$python" -c "
import cloudsdf, sys
v = cloudsdf.read(sys.argv[1])
assert v.info()['cloud_points_stored'] == 4000, v.info()
print('installed module', cloudsdf.__file__, cloudsdf.__version__)" "$work/sphere.vdb"
  else
    echo "no Python module installed (built without pybind11)"
  fi
fi
echo "package.consumer: ok"
