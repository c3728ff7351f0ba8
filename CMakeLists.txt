cmake_minimum_required(VERSION 3.18)
project(cloudsdf VERSION 0.1.0 LANGUAGES C CXX)

# Point cloud -> signed distance volume (Nelson & Papanikolopoulos, IROS 2020).
# Layout: the library `cloudsdf` (include/cloudsdf/ public, one header per
# stage; src/core/ the pipeline, src/studies/ what is built on it, src/detail/
# private headers); the CLI `cloudsdf` (tools/cloudsdf/, one file per
# subcommand); benchmarks (tools/bench/); tests (tests/, one file per stage).

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Sanitizers and fuzzing (tools/sanitize.sh, docs/hardening.md): everything,
# the library and its tests included, built with ASan + UBSan; CLOUDSDF_FUZZ
# adds libFuzzer's coverage and the harnesses in tests/fuzz (clang only).
option(CLOUDSDF_SANITIZE "build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(CLOUDSDF_FUZZ "build the libFuzzer harnesses in tests/fuzz (clang, implies CLOUDSDF_SANITIZE)" OFF)
if(CLOUDSDF_SANITIZE OR CLOUDSDF_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CLOUDSDF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CLOUDSDF_FUZZ needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB
     /usr/lib/cmake/OpenVDB /usr/local/lib/cmake/OpenVDB)
# TBB's own config first: OpenVDB's find module then reuses its targets.
find_package(TBB CONFIG REQUIRED)
find_package(OpenVDB REQUIRED COMPONENTS openvdb)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Qhull REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(CLI11 CONFIG QUIET)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(PNG REQUIRED)
# xxHash (libxxhash-dev), header only: the volumes' content-derived UUID
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)
# Debian's VTK (pulled in by PCL's io module) names MPI::MPI_C in its targets.
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree filters io)

# --- the library: two layers ------------------------------------------------
# src/core/     the pipeline: read, filter, normalize, views, visibility,
#               distance, volume, mesh, sample, measure, render, files
# src/studies/  what is built on it: the paper's evaluation (eval), mesh SDFs
#               (mesh_sdf), synthetic shapes (synth), DeepSDF's preprocess
# src/detail/   private headers (namespace cloudsdf::detail), seen by src/
#               only: nothing outside the library includes them
# Public headers: include/cloudsdf/, one per stage. Each layer is an object
# library that names what it uses; both are compiled once, position-
# independent (the Python module links them), into the static libcloudsdf.a
# that the CLI, benchmarks and tests link, and the shared libcloudsdf.so that
# `cmake --install` installs as cloudsdf::cloudsdf (its PCL, Qhull, OpenMesh,
# libzip and libpng stay private to it).
include(GNUInstallDirs)
function(cloudsdf_public_usage target)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_definitions(${target} PUBLIC CLOUDSDF_VERSION="${PROJECT_VERSION}" _USE_MATH_DEFINES)
  target_link_libraries(${target} PUBLIC OpenVDB::openvdb TBB::tbb Eigen3::Eigen)
endfunction()
function(cloudsdf_layer target)
  add_library(${target} OBJECT ${ARGN})
  cloudsdf_public_usage(${target})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-deprecated-declarations)
endfunction()

# PCL is heavy: only the units under src/core/pcl/ see its headers.
file(GLOB CLOUDSDF_PCL_SOURCES CONFIGURE_DEPENDS src/core/pcl/*.cpp)
add_library(cloudsdf_pcl OBJECT ${CLOUDSDF_PCL_SOURCES})
set_target_properties(cloudsdf_pcl PROPERTIES LINKER_LANGUAGE CXX POSITION_INDEPENDENT_CODE ON)
target_include_directories(cloudsdf_pcl PRIVATE include src ${PCL_INCLUDE_DIRS})
target_compile_definitions(cloudsdf_pcl PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(cloudsdf_pcl PRIVATE Eigen3::Eigen)

file(GLOB CLOUDSDF_CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp)
cloudsdf_layer(cloudsdf_core ${CLOUDSDF_CORE_SOURCES})
target_link_libraries(cloudsdf_core PRIVATE Qhull::qhull_r OpenMeshCore nlohmann_json::nlohmann_json
                      PkgConfig::LIBZIP PNG::PNG)
target_include_directories(cloudsdf_core SYSTEM PRIVATE ${XXHASH_INCLUDE_DIR})

file(GLOB CLOUDSDF_STUDIES_SOURCES CONFIGURE_DEPENDS src/studies/*.cpp)
cloudsdf_layer(cloudsdf_studies ${CLOUDSDF_STUDIES_SOURCES})
target_link_libraries(cloudsdf_studies PRIVATE nlohmann_json::nlohmann_json)

set(CLOUDSDF_OBJECTS $<TARGET_OBJECTS:cloudsdf_core> $<TARGET_OBJECTS:cloudsdf_pcl>
    $<TARGET_OBJECTS:cloudsdf_studies>)
function(cloudsdf_library_usage target)
  cloudsdf_public_usage(${target})
  target_link_libraries(${target}
    PRIVATE Qhull::qhull_r OpenMeshCore nlohmann_json::nlohmann_json
            PkgConfig::LIBZIP PNG::PNG ${PCL_LIBRARIES})
endfunction()
add_library(cloudsdf STATIC ${CLOUDSDF_OBJECTS})
cloudsdf_library_usage(cloudsdf)
add_library(cloudsdf_shared SHARED ${CLOUDSDF_OBJECTS})
cloudsdf_library_usage(cloudsdf_shared)
set_target_properties(cloudsdf_shared PROPERTIES OUTPUT_NAME cloudsdf EXPORT_NAME cloudsdf
                      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})

# --- the command-line program: build/cloudsdf -------------------------------
file(GLOB CLOUDSDF_CLI_SOURCES CONFIGURE_DEPENDS tools/cloudsdf/*.cpp)
add_executable(cloudsdf_cli ${CLOUDSDF_CLI_SOURCES})
set_target_properties(cloudsdf_cli PROPERTIES OUTPUT_NAME cloudsdf
                      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(cloudsdf_cli PRIVATE cloudsdf nlohmann_json::nlohmann_json)
target_compile_options(cloudsdf_cli PRIVATE -Wall -Wextra)

# --- benchmarks: build/cloudsdf-bench ----------------------------------------
file(GLOB CLOUDSDF_BENCH_SOURCES CONFIGURE_DEPENDS tools/bench/*.cpp)
if(CLOUDSDF_BENCH_SOURCES)
  add_executable(cloudsdf_bench ${CLOUDSDF_BENCH_SOURCES} tools/cloudsdf/heap.cpp)  # the command's heap set-up
  set_target_properties(cloudsdf_bench PROPERTIES OUTPUT_NAME cloudsdf-bench
                        RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_link_libraries(cloudsdf_bench PRIVATE cloudsdf nlohmann_json::nlohmann_json)
endif()

# --- the Python module: build/python/cloudsdf*.so (python/, docs/python.md) --
# For Debian's /usr/bin/python3 (numpy, pyopenvdb), through Debian's pybind11;
# built when pybind11 is found (not in sanitizer builds: python3 is not).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
option(CLOUDSDF_PYTHON "build the Python module (pybind11; skipped when it is not found)" ON)
if(CLOUDSDF_PYTHON AND NOT CLOUDSDF_SANITIZE AND NOT CLOUDSDF_FUZZ)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG QUIET)
  if(pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(STATUS "pybind11 not found: no Python module (apt-get install pybind11-dev python3-pybind11)")
  endif()
endif()

# --- install, CMake package, .deb (docs/packaging.md) --------------------------
include(CMakePackageConfigHelpers)
install(TARGETS cloudsdf_shared EXPORT cloudsdfTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS cloudsdf_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/cloudsdf DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(CLOUDSDF_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/cloudsdf)
install(EXPORT cloudsdfTargets NAMESPACE cloudsdf:: DESTINATION ${CLOUDSDF_CMAKE_DIR})
configure_package_config_file(cmake/cloudsdfConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/cloudsdfConfig.cmake INSTALL_DESTINATION ${CLOUDSDF_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/cloudsdfConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/cloudsdfConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/cloudsdfConfigVersion.cmake
        DESTINATION ${CLOUDSDF_CMAKE_DIR})

set(CPACK_PACKAGE_NAME cloudsdf)
set(CPACK_PACKAGE_VENDOR cloudsdf)
set(CPACK_PACKAGE_CONTACT "cloudsdf maintainers <cloudsdf@example.org>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "signed distance volumes from point clouds (CLI, C++ library, Python module)")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)  # runtime Depends from the binaries' shared libraries
# Not shared libraries: numpy for the module; the headers of the public API
# for the CMake package (cloudsdf::cloudsdf).
set(CLOUDSDF_DEB_DEPENDS "")
if(TARGET cloudsdf_python)
  math(EXPR CLOUDSDF_PYTHON_NEXT_MINOR "${Python_VERSION_MINOR} + 1")
  set(CLOUDSDF_DEB_DEPENDS "python3 (>= ${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}), python3 (<< ${Python_VERSION_MAJOR}.${CLOUDSDF_PYTHON_NEXT_MINOR}), python3-numpy")
endif()
set(CPACK_DEBIAN_PACKAGE_DEPENDS "${CLOUDSDF_DEB_DEPENDS}")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libopenvdb-dev, libtbb-dev, libeigen3-dev, python3-openvdb")
include(CPack)

# --- tests -------------------------------------------------------------------
include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(CLOUDSDF_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
