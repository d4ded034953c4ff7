rigcal_test(tools_rigcal_test SOURCES command_test.cpp capture_command_test.cpp LINKS rigcal_cli rigcal_daemon)
rigcal_test(tools_rigcal_sim_test SOURCES sim_commands_test.cpp
  LINKS rigcal_cli rigcal_epoch rigcal_field nlohmann_json::nlohmann_json)
rigcal_test(tools_rigcal_decode_test SOURCES decode_command_test.cpp
  LINKS rigcal_cli rigcal_decode opencv_imgproc opencv_imgcodecs)
