#!/usr/bin/env bash
# ctest package.deb: `cpack -G DEB` from the build makes a .deb whose Depends
# come from its binaries' shared libraries (dpkg-shlibdeps) and which holds
# the CLI, the library, the headers, the CMake package and the Python module
# where Debian looks for them. Exit 77 (skip) without dpkg-deb/dpkg-shlibdeps.
# usage: deb.sh BUILD_DIR WORK_DIR
set -euo pipefail
build=$(cd "$1" && pwd) work=$2
command -v dpkg-deb >/dev/null && command -v dpkg-shlibdeps >/dev/null \
  || { echo "dpkg-deb or dpkg-shlibdeps missing (dpkg-dev): skipped"; exit 77; }
rm -rf "$work" && mkdir -p "$work"
(cd "$work" && cpack --config "$build/CPackConfig.cmake" -G DEB -B "$work" >"$work/cpack.log" 2>&1) \
  || { cat "$work/cpack.log"; echo "FAIL: cpack" >&2; exit 1; }
deb=$(ls "$work"/cloudsdf_*.deb)
echo "made $(basename "$deb"), $(stat -c %s "$deb") bytes"
depends=$(dpkg-deb -f "$deb" Depends)
echo "Depends: $depends"
fail() { echo "FAIL: $*" >&2; exit 1; }
for lib in libopenvdb libtbb libqhull libpcl-common libzip libpng libc6 libstdc++6; do
  grep -q "$lib" <<<"$depends" || fail "Depends lacks $lib"
done
if grep -q 'dist-packages' < <(dpkg-deb -c "$deb"); then
  grep -q "python3-numpy" <<<"$depends" || fail "Depends lacks python3-numpy"
fi
contents=$(dpkg-deb -c "$deb" | awk '{print $6}')
for f in ./usr/bin/cloudsdf ./usr/include/cloudsdf/volume.h ./usr/lib/cmake/cloudsdf/cloudsdfConfig.cmake \
         ./usr/lib/cmake/cloudsdf/cloudsdfTargets.cmake; do
  grep -qx "$f" <<<"$contents" || fail "the .deb lacks $f"
done
grep -q '^./usr/lib/libcloudsdf.so' <<<"$contents" || fail "the .deb lacks libcloudsdf.so"
if [ -n "$(ls "$build"/python/cloudsdf*.so 2>/dev/null)" ]; then
  grep -q '^./usr/lib/python3/dist-packages/cloudsdf.*\.so$' <<<"$contents" || fail "the .deb lacks the Python module"
fi
echo "package.deb: ok"
