# A program outside this tree that uses the installed CMake package, as a
# user's project would (ctest package.consumer builds it against a fresh
# `cmake --install` prefix: tests/consumer/run.sh).
cmake_minimum_required(VERSION 3.18)
project(cloudsdf_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(cloudsdf 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE cloudsdf::cloudsdf)
