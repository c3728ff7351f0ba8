# The Python module `cloudsdf` (cloudsdf_module.cpp): a thin pybind11 layer
# over the library's calls, the same ones the CLI's subcommands make. It
# links the static, position-independent libcloudsdf.a (no PCL headers in its
# compile), so the module is one self-contained file:
# build/python/cloudsdf.cpython-3XY-<arch>.so (PYTHONPATH=build/python).
pybind11_add_module(cloudsdf_python cloudsdf_module.cpp)
set_target_properties(cloudsdf_python PROPERTIES OUTPUT_NAME cloudsdf
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(cloudsdf_python PRIVATE cloudsdf)
target_compile_options(cloudsdf_python PRIVATE -Wall -Wextra)

# Installed into the dist-packages directory Debian's python3 searches for
# the install prefix: <prefix>/lib/python3/dist-packages for /usr (the .deb),
# <prefix>/lib/python3.X/dist-packages otherwise (/usr/local). Decided at
# install time: cpack installs into /usr whatever the configured prefix.
set(CLOUDSDF_PYTHON_INSTALL_DIR "" CACHE STRING
    "install directory of the Python module relative to the prefix (empty: Debian's dist-packages)")
install(CODE "
  set(_dir \"${CLOUDSDF_PYTHON_INSTALL_DIR}\")
  if(NOT _dir)
    if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
      set(_dir lib/python3/dist-packages)
    else()
      set(_dir lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages)
    endif()
  endif()
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/\${_dir}\" TYPE MODULE
       FILES \"$<TARGET_FILE:cloudsdf_python>\")
")
