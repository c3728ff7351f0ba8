# libFuzzer harnesses, one per reader: <build>/fuzz/fuzz_*. Built only with
# -DCLOUDSDF_FUZZ=ON (clang-14 + libfuzzer-14-dev); run by tools/sanitize.sh.
# The cloud and mesh harnesses link just the reader units (light, no
# OpenVDB), so they build in a minute; fuzz_vdb links the whole library.
add_library(cloudsdf_readers STATIC
  ${PROJECT_SOURCE_DIR}/src/core/io.cpp ${PROJECT_SOURCE_DIR}/src/core/pcd_reader.cpp
  ${PROJECT_SOURCE_DIR}/src/core/mesh_read.cpp ${PROJECT_SOURCE_DIR}/src/core/atomic_file.cpp
  ${PROJECT_SOURCE_DIR}/src/core/read_bytes.cpp)
target_include_directories(cloudsdf_readers PUBLIC ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(cloudsdf_readers PRIVATE CLOUDSDF_VERSION="${PROJECT_VERSION}")
target_link_libraries(cloudsdf_readers PUBLIC Eigen3::Eigen)

file(GLOB CLOUDSDF_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${CLOUDSDF_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  if(name STREQUAL "fuzz_vdb")
    target_link_libraries(${name} PRIVATE cloudsdf)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  else()
    target_link_libraries(${name} PRIVATE cloudsdf_readers)
  endif()
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
