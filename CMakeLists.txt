# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.25)
project(rigcal VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The libraries go into the Python module (a shared object) as well as into
# the programs.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(RIGCAL_WERROR "Treat compiler warnings as errors" OFF)
option(RIGCAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RIGCAL_BUILD_TESTS "Build the test suite" ON)
option(RIGCAL_BUILD_BENCH "Build the benchmarks" ON)
option(RIGCAL_FUZZ "Build the libFuzzer targets (clang; scripts/fuzz.sh)" OFF)
# Under the sanitizers a Python interpreter cannot load the module without
# preloading their runtime: the asan and fuzz builds leave it out.
if(RIGCAL_SANITIZE OR RIGCAL_FUZZ)
  set(rigcal_python_default OFF)
else()
  set(rigcal_python_default ON)
endif()
option(RIGCAL_BUILD_PYTHON "Build the Python module rigcal (pybind11)" ${rigcal_python_default})

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RigcalWarnings)
include(RigcalDependencies)
include(RigcalInstall)

# The dependency graph, bottom up: util <- image <- calib/*; util <- capture;
# capture + calib <- engine (where they meet); util <- web; engine + web <-
# tools (executables only). capture/ never links calib/.
add_subdirectory(util)
add_subdirectory(image)
add_subdirectory(calib)
add_subdirectory(capture)
add_subdirectory(engine)
add_subdirectory(web)
add_subdirectory(tools)
add_subdirectory(systemd)
if(RIGCAL_BUILD_PYTHON)
  add_subdirectory(python)
endif()
include(RigcalPackage)

if(RIGCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
elseif(RIGCAL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(RIGCAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
