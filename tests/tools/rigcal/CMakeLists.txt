# SPDX-License-Identifier: Apache-2.0
rigcal_test(tools_rigcal_test SOURCES command_test.cpp capture_command_test.cpp help_test.cpp
  LINKS rigcal_cli rigcal_engine)
rigcal_test(tools_rigcal_sim_test SOURCES sim_commands_test.cpp
  LINKS rigcal_cli rigcal_epoch rigcal_field rigcal_result nlohmann_json::nlohmann_json)
rigcal_test(tools_rigcal_decode_test SOURCES decode_command_test.cpp
  LINKS rigcal_cli rigcal_decode opencv_imgproc opencv_imgcodecs)
rigcal_test(tools_rigcal_calibrate_test SOURCES calibrate_command_test.cpp calibrate_bad_input_test.cpp
  LINKS rigcal_cli rigcal_result rigcal_sim rigcal_adjust nlohmann_json::nlohmann_json)
find_package(yaml-cpp REQUIRED)
rigcal_test(tools_rigcal_field_capture_test SOURCES field_capture_command_test.cpp
  LINKS rigcal_cli rigcal_epoch rigcal_result rigcal_sim yaml-cpp opencv_calib3d)
rigcal_test(tools_rigcal_export_test SOURCES export_command_test.cpp
  LINKS rigcal_cli rigcal_result rigcal_sim)
# The report in headless chromium (scripts/install-deps.sh installs it).
rigcal_test(tools_rigcal_report_browser_test SOURCES report_browser_test.cpp
  LINKS rigcal_cli rigcal_sim rigcal_board rigcal_field rigcal_util nlohmann_json::nlohmann_json
    opencv_imgcodecs opencv_imgproc)
rigcal_test(tools_rigcal_live_view_test SOURCES live_view_test.cpp
  LINKS rigcal_cli rigcal_util fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
add_test(NAME capture_terminal_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/capture_terminal_test.sh $<TARGET_FILE:rigcal>)
set_tests_properties(capture_terminal_test PROPERTIES TIMEOUT 900 COST 50)
rigcal_test(tools_rigcal_target_test SOURCES target_command_test.cpp field_layout_command_test.cpp
  LINKS rigcal_cli rigcal_field)
rigcal_test(tools_rigcal_simulate_board_test SOURCES simulate_board_test.cpp
  LINKS rigcal_cli rigcal_result nlohmann_json::nlohmann_json)
rigcal_test(tools_rigcal_demo_command_test SOURCES demo_command_test.cpp LINKS rigcal_cli)
rigcal_test(tools_rigcal_apply_test SOURCES apply_commands_test.cpp
  LINKS rigcal_cli rigcal_apply rigcal_result rigcal_sim opencv_imgcodecs)
