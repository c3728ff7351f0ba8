#!/usr/bin/env bash
# The sanitizer job (docs/hardening.md): builds everything with clang-14,
# AddressSanitizer + UndefinedBehaviorSanitizer and libFuzzer's coverage into
# build-asan/ (-DCLOUDSDF_FUZZ=ON), runs the unit tests under it (the slow
# pipeline tests filtered out), then each fuzz harness for FUZZ_SECONDS
# (default 60) on its seeds (tests/fuzz/make_seeds.py) plus the regression
# corpus (tests/fuzz/regressions/). Exits nonzero on any test failure,
# sanitizer report or fuzzer finding; findings are left in build-asan/fuzz/findings/.
#
#     bash tools/sanitize.sh                 # the CI job
#     FUZZ_SECONDS=600 bash tools/sanitize.sh  # the 10-minute runs of the note
#     SKIP_TESTS=1 / SKIP_FUZZ=1             # one half only
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=${SANITIZE_BUILD:-build-asan}
seconds=${FUZZ_SECONDS:-60}
start=$(date +%s)
stamp() { echo "sanitize: $* ($(( $(date +%s) - start )) s)"; }

for tool in clang-14 clang++-14; do
  command -v "$tool" >/dev/null || { echo "sanitize: $tool missing (bash tools/install-deps.sh)" >&2; exit 1; }
done
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(dirname "$root")}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCLOUDSDF_FUZZ=ON >/dev/null
# SANITIZE_TARGETS: build only these (with SANITIZE_TESTS, the tests they hold)
harnesses="fuzz_cloud_ply fuzz_cloud_pcd fuzz_cloud_xyz fuzz_mesh_obj fuzz_mesh_off fuzz_mesh_ply fuzz_mesh_stl fuzz_vdb"
# shellcheck disable=SC2086
cmake --build "$build" -j "${JOBS:-2}" ${SANITIZE_TARGETS:+--target $SANITIZE_TARGETS cloudsdf_cli $harnesses}
stamp "built"

# Leaks are errors; a size read from a corrupt file that asks for more than
# 4 GiB gets nullptr (std::bad_alloc), which the readers must turn into an
# InputError, as in a Release build.
export ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1:max_allocation_size_mb=4096:abort_on_error=1:symbolize=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:report_error_type=1:suppressions=$root/tests/fuzz/ubsan.supp

if [ -z "${SKIP_TESTS:-}" ]; then
  # Pipeline tests that take minutes under ASan (full-size conversions,
  # preprocess runs, timing claims) are left to the normal suite.
  # The packaging tests install and build against the (instrumented) build, or
  # load it into an uninstrumented python3 or Blender: not for this build.
  slow='Corn50|Quickly|SameBytes|PreprocessCli|MeasurePipeline|MeasureDiagnostics|Shared|EndToEnd|Plant|PythonOpenVdb|package\.|pyopenvdb\.|blender\.|python\.module'
  # SANITIZE_TESTS: a ctest -R regex to run fewer (CI: the readers' tests,
  # the ones verified under ASan so far; docs/hardening.md)
  ctest --test-dir "$build" --output-on-failure -j "${JOBS:-2}" --timeout 1200 -E "$slow" \
    ${SANITIZE_TESTS:+-R "$SANITIZE_TESTS"}
  stamp "unit tests passed"
fi

if [ -z "${SKIP_FUZZ:-}" ]; then
  fuzz=$build/fuzz
  rm -rf "$fuzz/seeds" "$fuzz/corpus"
  python3 tests/fuzz/make_seeds.py "$fuzz/seeds"
  # The .vdb seed: a small sphere volume from the CLI itself.
  mkdir -p "$fuzz/seeds/fuzz_vdb"
  # (made by the Release build where check.sh left one: the seed is input, not under test)
  cli=build/cloudsdf
  [ -x "$cli" ] || cli=$build/cloudsdf
  "$cli" synth sphere -q --density 5 -o "$fuzz/seeds/sphere.ply"
  "$cli" convert "$fuzz/seeds/sphere.ply" -q --resolution 16 --views 8 -o "$fuzz/seeds/fuzz_vdb/sphere.vdb"
  # the old layout (OpenVDB point grids), and the sphere re-saved by pyopenvdb
  # as half floats, where present: the tree walk reads all three
  cp tests/data/legacy/plant2_0.1.0.vdb "$fuzz/seeds/fuzz_vdb/"
  # (Debian's python3 has pyopenvdb; a pyenv one on PATH may not)
  py=/usr/bin/python3
  [ -x "$py" ] || py=python3
  "$py" tests/python/vdb_resave.py "$fuzz/seeds/fuzz_vdb/sphere.vdb" "$fuzz/seeds/fuzz_vdb/sphere-half.vdb" half \
    2>/dev/null || rm -f "$fuzz/seeds/fuzz_vdb/sphere-half.vdb"
  regressions() {  # harness -> the regression files of its reader
    case $1 in
      fuzz_cloud_ply) ls tests/fuzz/regressions/cloud/*.ply ;;
      fuzz_cloud_pcd) ls tests/fuzz/regressions/cloud/*.pcd ;;
      fuzz_cloud_xyz) ls tests/fuzz/regressions/cloud/*.xyz ;;
      fuzz_mesh_*) ls tests/fuzz/regressions/mesh/*."${1#fuzz_mesh_}" ;;
      fuzz_vdb) ls tests/fuzz/regressions/vdb/*.vdb 2>/dev/null || true ;;
    esac
  }
  mkdir -p "$fuzz/findings"
  failed=0
  for harness in $harnesses; do
    corpus=$fuzz/corpus/$harness
    mkdir -p "$corpus"
    cp "$fuzz/seeds/$harness"/* "$corpus"/
    for f in $(regressions "$harness"); do cp "$f" "$corpus"/; done
    # One core each; a finding is a crash, a sanitizer report, an input that
    # takes over 10 s, or more than 2 GiB resident.
    maxlen=65536
    [ "$harness" = fuzz_vdb ] && maxlen=400000  # the 16^3 seed volume is ~260 KB
    # fuzz_vdb mutates the trees too: src/vdb_check.cpp walks them before
    # OpenVDB 10 reads them (docs/hardening.md)
    if "$fuzz/$harness" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
         -malloc_limit_mb=4096 -max_len="$maxlen" -print_final_stats=1 \
         -artifact_prefix="$fuzz/findings/$harness-" "$corpus" >"$fuzz/$harness.log" 2>&1; then
      stamp "$harness: $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$fuzz/$harness.log" | grep -o '[0-9]*$') executions, no findings"
    else
      failed=1
      stamp "$harness: FINDING (see $fuzz/$harness.log, $fuzz/findings/)"
      tail -n 40 "$fuzz/$harness.log"
    fi
  done
  [ "$failed" -eq 0 ] || { echo "sanitize: fuzz findings; keep each (small) input in tests/fuzz/regressions/" >&2; exit 1; }
fi
stamp "done"
