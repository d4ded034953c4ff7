rigcal_library(rigcal_util
  SOURCES atomic_file.cpp log.cpp
  PUBLIC_LINKS spdlog::spdlog)
