# SPDX-License-Identifier: Apache-2.0
rigcal_test(web_test SOURCES field_web_server_test.cpp
  LINKS rigcal_web nlohmann_json::nlohmann_json Threads::Threads)
rigcal_test(web_browser_test SOURCES field_page_browser_test.cpp
  LINKS rigcal_web rigcal_engine rigcal_virtual_rig nlohmann_json::nlohmann_json Threads::Threads)
