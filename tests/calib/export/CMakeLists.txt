# SPDX-License-Identifier: Apache-2.0
find_package(yaml-cpp REQUIRED)
# Debian's python3 (python3-mrcal is packaged for it), not one earlier on PATH.
find_program(RIGCAL_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RIGCAL_SYSTEM_PYTHON)
  set(RIGCAL_SYSTEM_PYTHON python3)
endif()
rigcal_test(calib_export_test SOURCES export_test.cpp pinhole_fit_test.cpp fisheye_export_test.cpp
  LINKS rigcal_export rigcal_sim yaml-cpp fmt::fmt nlohmann_json::nlohmann_json opencv_calib3d)
target_compile_definitions(calib_export_test PRIVATE RIGCAL_SYSTEM_PYTHON="${RIGCAL_SYSTEM_PYTHON}")
