rigcal_test(tools_web_test SOURCES field_web_server_test.cpp
  LINKS rigcal_web nlohmann_json::nlohmann_json Threads::Threads)
