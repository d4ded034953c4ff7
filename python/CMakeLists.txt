# SPDX-License-Identifier: Apache-2.0
# The Python module rigcal (docs/python.md): the package python/rigcal/ with
# the extension _rigcal, built with pybind11 for Debian's python3 (not one
# that comes earlier on PATH: cmake/RigcalDependencies.cmake), laid out in the build tree as
# <build>/python/rigcal/ so that PYTHONPATH=<build>/python imports it.
set(package_dir ${PROJECT_BINARY_DIR}/python/rigcal)
pybind11_add_module(rigcal_python MODULE rigcal_module.cpp)
set_target_properties(rigcal_python PROPERTIES OUTPUT_NAME _rigcal
  LIBRARY_OUTPUT_DIRECTORY ${package_dir})
target_link_libraries(rigcal_python PRIVATE rigcal_apply rigcal_result rigcal_decode rigcal_field
  rigcal_cli nlohmann_json::nlohmann_json opencv_core opencv_imgproc)
rigcal_target_defaults(rigcal_python)

set(python_sources ${CMAKE_CURRENT_SOURCE_DIR}/rigcal/__init__.py)
add_custom_command(OUTPUT ${package_dir}/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy ${python_sources} ${package_dir}/
  DEPENDS ${python_sources} VERBATIM)
add_custom_target(rigcal_python_package ALL DEPENDS ${package_dir}/__init__.py)
add_dependencies(rigcal_python rigcal_python_package)

# lib/python3.X/dist-packages: on Debian's sys.path under /usr/local (cmake
# --install's usual prefix) and under /usr (the package).
set(RIGCAL_PYTHON_INSTALL_DIR
    lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
    CACHE STRING "where the module rigcal is installed, relative to the prefix")
rigcal_install_split(rigcal_python ${RIGCAL_PYTHON_INSTALL_DIR}/rigcal)
install(FILES ${python_sources} DESTINATION ${RIGCAL_PYTHON_INSTALL_DIR}/rigcal
        COMPONENT runtime)
