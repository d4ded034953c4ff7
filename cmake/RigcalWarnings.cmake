# SPDX-License-Identifier: Apache-2.0
# Project-wide compile options, applied to every rigcal target through
# rigcal_target_defaults(). Third-party headers come in as SYSTEM includes so
# their warnings do not trip -Werror.
add_library(rigcal_build_flags INTERFACE)
target_compile_options(rigcal_build_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
  -Woverloaded-virtual -Wimplicit-fallthrough -Wno-missing-field-initializers)
if(RIGCAL_WERROR)
  target_compile_options(rigcal_build_flags INTERFACE -Werror)
endif()
if(RIGCAL_SANITIZE)
  target_compile_options(rigcal_build_flags INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
    # gcc's maybe-uninitialized analysis is unreliable with ASan's
    # instrumentation (gcc's manual says so under -fsanitize=address; Eigen's
    # check_for_aliasing trips it at -O1). The ci build keeps the warning.
    -Wno-maybe-uninitialized)
  target_link_options(rigcal_build_flags INTERFACE -fsanitize=address,undefined)
endif()

if(RIGCAL_FUZZ)
  # Coverage for libFuzzer in every rigcal library; the fuzz targets add
  # -fsanitize=fuzzer (its main) at link time (tests/fuzz/).
  target_compile_options(rigcal_build_flags INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  target_link_options(rigcal_build_flags INTERFACE -fsanitize=address,undefined)
endif()

function(rigcal_target_defaults target)
  target_link_libraries(${target} PRIVATE rigcal_build_flags)
endfunction()

# rigcal_library(NAME SOURCES ... [PUBLIC_LINKS ...] [PRIVATE_LINKS ...])
# One library per module folder; the folder's parent is the include root, so
# code includes "calib/model/camera_model.h".
function(rigcal_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LINKS;PRIVATE_LINKS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_LINKS} PRIVATE ${ARG_PRIVATE_LINKS})
  rigcal_target_defaults(${name})
endfunction()

# rigcal_test(NAME SOURCES ... LINKS ...): one GoogleTest executable, its
# tests registered with ctest one by one.
function(rigcal_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINKS} GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    RIGCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RIGCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  rigcal_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 NO_PRETTY_VALUES PROPERTIES TIMEOUT 1500)
endfunction()
