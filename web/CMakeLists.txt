# SPDX-License-Identifier: Apache-2.0
# The field web page (cpp-httplib): served by `rigcal capture --web` and
# `rigcal web`. Knows nothing of the daemon: it talks to a FieldSource.
rigcal_library(rigcal_web
  SOURCES command_source.cpp field_page.cpp field_web_server.cpp
  PUBLIC_LINKS rigcal_util
  PRIVATE_LINKS PkgConfig::HTTPLIB fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
