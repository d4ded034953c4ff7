# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets over the parsers of untrusted input (scripts/fuzz.sh), and
# in the ordinary builds the same targets as replay programs: every seed in
# corpus/<target>/ and every input that once crashed, crashes/<target>/, run
# through the target as a ctest test (under ASan in the asan preset).

set(RIGCAL_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR})

# rigcal_fuzz_target(NAME SOURCES ... LINKS ... [CORPORA dir...])
function(rigcal_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS;CORPORA" ${ARGN})
  if(NOT ARG_CORPORA)
    set(ARG_CORPORA ${name})
  endif()
  if(RIGCAL_FUZZ)
    add_executable(fuzz_${name} ${ARG_SOURCES})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${name} ${ARG_SOURCES} ${RIGCAL_FUZZ_DIR}/replay_main.cpp)
    set(dirs)
    foreach(corpus ${ARG_CORPORA})
      list(APPEND dirs ${RIGCAL_FUZZ_DIR}/corpus/${corpus} ${RIGCAL_FUZZ_DIR}/crashes/${corpus})
    endforeach()
    add_test(NAME fuzz_replay_${name} COMMAND fuzz_${name} ${dirs})
    set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 300)
  endif()
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_LINKS})
  rigcal_target_defaults(fuzz_${name})
endfunction()

# The daemon's parsers and the detections JSON on their own: the fuzz build
# need not compile the whole daemon (capture, decoding, adjustment) or the
# decoder for them.
add_library(rigcal_fuzz_detections STATIC ${PROJECT_SOURCE_DIR}/calib/decode/detections.cpp)
target_link_libraries(rigcal_fuzz_detections PUBLIC rigcal_field nlohmann_json::nlohmann_json)
rigcal_target_defaults(rigcal_fuzz_detections)
# config.h carries the live-status options (engine/live_status.h) and
# the export formats (calib/export/export.h): their headers, not their code;
# of the exports only the format names (export_format.cpp), not the fitting.
add_library(rigcal_fuzz_daemon_parsers STATIC
  ${PROJECT_SOURCE_DIR}/engine/config.cpp ${PROJECT_SOURCE_DIR}/engine/control_socket.cpp
  ${PROJECT_SOURCE_DIR}/calib/export/export_format.cpp)
target_include_directories(rigcal_fuzz_daemon_parsers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rigcal_fuzz_daemon_parsers PUBLIC rigcal_util rigcal_result
  rigcal_fuzz_detections rigcal_image opencv_core PRIVATE fmt::fmt Threads::Threads PkgConfig::INIH)
rigcal_target_defaults(rigcal_fuzz_daemon_parsers)

# The residuals sidecar's reader alone (residuals.cpp), not the report it
# belongs to (rigcal_report links the adjustment).
add_library(rigcal_fuzz_residuals STATIC ${PROJECT_SOURCE_DIR}/calib/report/residuals.cpp)
target_link_libraries(rigcal_fuzz_residuals PUBLIC rigcal_result rigcal_field rigcal_model
  rigcal_util nlohmann_json::nlohmann_json Eigen3::Eigen Ceres::ceres)
rigcal_target_defaults(rigcal_fuzz_residuals)

rigcal_fuzz_target(field SOURCES targets/field_fuzz.cpp LINKS rigcal_field)
rigcal_fuzz_target(epoch_json SOURCES targets/epoch_json_fuzz.cpp LINKS rigcal_epoch)
rigcal_fuzz_target(detections SOURCES targets/detections_fuzz.cpp LINKS rigcal_fuzz_detections)
rigcal_fuzz_target(result SOURCES targets/result_fuzz.cpp LINKS rigcal_result)
rigcal_fuzz_target(result_export SOURCES targets/result_export_fuzz.cpp
  LINKS rigcal_result rigcal_export)
rigcal_fuzz_target(residuals SOURCES targets/residuals_fuzz.cpp LINKS rigcal_fuzz_residuals)
rigcal_fuzz_target(daemon_config SOURCES targets/daemon_config_fuzz.cpp LINKS rigcal_fuzz_daemon_parsers)
rigcal_fuzz_target(image SOURCES targets/image_fuzz.cpp LINKS rigcal_image
  CORPORA image_png image_jpeg image_pgm)
rigcal_fuzz_target(control_socket SOURCES targets/control_socket_fuzz.cpp
  LINKS rigcal_fuzz_daemon_parsers nlohmann_json::nlohmann_json)
