# SPDX-License-Identifier: Apache-2.0
# Tests mirror the source tree.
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
add_subdirectory(fuzz)

# One style for the whole tree (.clang-format).
add_test(NAME clang_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(clang_format PROPERTIES TIMEOUT 120)
# Every source file names its licence (LICENSE).
add_test(NAME spdx_headers COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-spdx.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(spdx_headers PROPERTIES TIMEOUT 60)
add_subdirectory(package)
