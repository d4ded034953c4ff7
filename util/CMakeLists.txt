# SPDX-License-Identifier: Apache-2.0
rigcal_library(rigcal_util
  SOURCES atomic_file.cpp base64.cpp log.cpp progress.cpp
  PUBLIC_LINKS spdlog::spdlog
  PRIVATE_LINKS OpenSSL::Crypto)
