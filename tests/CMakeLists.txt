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
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CLOUDSDF_SHARED_DATA="${CLOUDSDF_SHARED_DATA}"
    CLOUDSDF_CLI="$<TARGET_FILE:cloudsdf_cli>"
    CLOUDSDF_PYTHON="${SYSTEM_PYTHON}"
    CLOUDSDF_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_dependencies(${name} cloudsdf_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# Smoke tests of the program itself.
add_test(NAME cli.help COMMAND cloudsdf_cli --help)
add_test(NAME cli.version COMMAND cloudsdf_cli --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "${PROJECT_VERSION}")
add_test(NAME cli.bad_input COMMAND cloudsdf_cli convert /nonexistent.ply -o ${CMAKE_CURRENT_BINARY_DIR}/never.vdb)
set_tests_properties(cli.bad_input PROPERTIES WILL_FAIL TRUE)

# The Slurm array workflow against a real slurmctld + slurmd + munged started
# on this machine (root; skipped where slurm-wlm and munge are absent; CI
# installs them). Both CPUs: it runs two array tasks at once.
add_test(NAME slurm.array
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/test_slurm.sh $<TARGET_FILE:cloudsdf_cli>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/slurm-run)
set_tests_properties(slurm.array PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 PROCESSORS 2)
