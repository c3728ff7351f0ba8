find_package(GTest REQUIRED)
include(GoogleTest)

# Real data lives beside the checkout (../shared/data); tests that use it skip
# cleanly when it is absent.
get_filename_component(CLOUDSDF_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
find_program(SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)

# One executable per test file, so each stage's tests build and fail alone.
file(GLOB CLOUDSDF_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${CLOUDSDF_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} support.cpp)
  target_link_libraries(${name} PRIVATE cloudsdf GTest::gtest_main nlohmann_json::nlohmann_json)
  # src/ too: a few tests check private parts (detail/cell_grid.h) directly
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${name} PRIVATE
    CLOUDSDF_SHARED_DATA="${CLOUDSDF_SHARED_DATA}"
    CLOUDSDF_CLI="$<TARGET_FILE:cloudsdf_cli>"
    CLOUDSDF_PYTHON="${SYSTEM_PYTHON}"
    CLOUDSDF_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_dependencies(${name} cloudsdf_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
# The filter's test compares with PCL's own class, which libcloudsdf.a leaves
# out of the programs that link it (src/detail/pcl_reference.h).
target_sources(test_filter PRIVATE $<TARGET_OBJECTS:cloudsdf_pcl>)

# Smoke tests of the program itself.
add_test(NAME cli.help COMMAND cloudsdf_cli --help)
add_test(NAME cli.version COMMAND cloudsdf_cli --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "${PROJECT_VERSION}")
# The program starts without PCL: loading it cost 17 ms of every command
# (src/detail/pcl_reference.h). Fails if a change pulls PCL back in.
add_test(NAME cli.starts_without_pcl
         COMMAND sh -c "ldd \"$1\" | grep libpcl && exit 1; ldd \"$1\" | grep -q libopenvdb" sh $<TARGET_FILE:cloudsdf_cli>)
add_test(NAME cli.bad_input COMMAND cloudsdf_cli convert /nonexistent.ply -o ${CMAKE_CURRENT_BINARY_DIR}/never.vdb)
set_tests_properties(cli.bad_input PROPERTIES WILL_FAIL TRUE)

# The Slurm array workflow against a real slurmctld + slurmd + munged started
# on this machine (root; skipped where slurm-wlm and munge are absent; CI
# installs them). Both CPUs: it runs two array tasks at once.
add_test(NAME slurm.array
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/test_slurm.sh $<TARGET_FILE:cloudsdf_cli>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/slurm-run)
set_tests_properties(slurm.array PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 PROCESSORS 2)

# Debian's pyopenvdb reads a default volume whole (readAll), "sdf" first
# (docs/volume-format.md); skipped without python3-openvdb.
add_test(NAME pyopenvdb.read_all
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python/vdb_readall.sh $<TARGET_FILE:cloudsdf_cli>
                 ${SYSTEM_PYTHON} ${CMAKE_CURRENT_BINARY_DIR}/vdb-readall)
set_tests_properties(pyopenvdb.read_all PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# Blender imports a default volume with "sdf" the grid shown (skipped without
# blender; CI installs it: CLOUDSDF_WITH_BLENDER in .ci/run).
find_program(BLENDER_PROGRAM blender)
set(CLOUDSDF_BLENDER "")
if(BLENDER_PROGRAM)
  set(CLOUDSDF_BLENDER ${BLENDER_PROGRAM})
endif()
add_test(NAME blender.import
         COMMAND bash -c "[ -n \"$1\" ] || { echo 'blender missing: skipped'; exit 77; }; d=$3; rm -rf $d && mkdir -p $d && \
$2 synth sphere -q --density 1000 -o $d/s.ply && $2 convert $d/s.ply -q --resolution 48 -o $d/s.vdb && \
$1 -b --factory-startup --python-exit-code 1 --python $4 -- $d/s.vdb && \
$2 synth sphere -q --radius 5 --density 20 -o $d/c.ply && $2 convert $d/c.ply -q --resolution 48 --frame cloud -o $d/c.vdb && \
$1 -b --factory-startup --python-exit-code 1 --python $4 -- $d/c.vdb 5"
                 _ "${CLOUDSDF_BLENDER}" $<TARGET_FILE:cloudsdf_cli> ${CMAKE_CURRENT_BINARY_DIR}/blender-run
                 ${CMAKE_CURRENT_SOURCE_DIR}/python/blender_import.py)
set_tests_properties(blender.import PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# cloudsdf-bench --peer times whole convert processes beside Open3D's HPR
# loop (tools/bench/peer.h) on a sparse synthetic sphere: the table's row
# read back, its times and ratio positive, then --json read by Python, two
# pairs and their median (skipped without Debian's python3-open3d, which
# install-deps.sh installs).
add_test(NAME bench.peer
         COMMAND bash -c "$1 -c 'import open3d' 2>/dev/null || { echo 'open3d missing: skipped'; exit 77; }; \
d=$4; rm -rf $d && mkdir -p $d && $2 synth sphere -q --density 300 -o $d/sphere.ply && \
$3 --peer $5 --peer-python $1 --pairs 1 --cloud $d/sphere.ply > $d/table.txt && cat $d/table.txt && \
awk '$1 ~ /sphere$/ && $2 > 0 && $5 > 0 && $6 > 0 { ok = 1 } END { exit !ok }' $d/table.txt && \
$3 --peer $5 --peer-python $1 --pairs 2 --cloud $d/sphere.ply --json > $d/report.json && \
$1 -c 'import json, sys; r = json.load(open(sys.argv[1]))[\"clouds\"][0]; \
assert len(r[\"ratio\"]) == 2 and all(x > 0 for x in r[\"ratio\"]), r; \
assert abs(r[\"ratio_median\"] - sum(r[\"ratio\"]) / 2) < 1e-12, r; print(\"json ok\", r[\"ratio_median\"])' $d/report.json"
                 _ "${SYSTEM_PYTHON}" $<TARGET_FILE:cloudsdf_cli> $<TARGET_FILE:cloudsdf_bench>
                 ${CMAKE_CURRENT_BINARY_DIR}/bench-peer-run ${CMAKE_SOURCE_DIR}/tools/bench/open3d_hpr.py)
set_tests_properties(bench.peer PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# The installed package: cmake --install into a temporary prefix, then a
# consumer project (tests/consumer) configured, built and run against it.
add_test(NAME package.consumer
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/consumer-run ${SYSTEM_PYTHON})
set_tests_properties(package.consumer PROPERTIES TIMEOUT 900)

# The Debian package: cpack -G DEB, its Depends and files (tests/consumer/deb.sh).
add_test(NAME package.deb
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/deb.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/deb-run)
set_tests_properties(package.deb PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)

# The Python module's tests (pytest, tests/python/test_module.py): skipped
# when the module was not built (no pybind11) or pytest is missing.
if(TARGET cloudsdf_python)
  set(CLOUDSDF_PYTHON_MODULE_DIR $<TARGET_FILE_DIR:cloudsdf_python>)
else()
  set(CLOUDSDF_PYTHON_MODULE_DIR "")
endif()
add_test(NAME python.module
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python/run_pytest.sh "${SYSTEM_PYTHON}"
                 "${CLOUDSDF_PYTHON_MODULE_DIR}" $<TARGET_FILE:cloudsdf_cli> ${CMAKE_CURRENT_BINARY_DIR}/pytest-run)
set_tests_properties(python.module PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
