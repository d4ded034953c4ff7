# SPDX-License-Identifier: Apache-2.0
# The epoch directory of docs/formats.md: sessions of epochs of camera images.
rigcal_library(rigcal_epoch
  SOURCES epoch.cpp
  PUBLIC_LINKS rigcal_util rigcal_image opencv_core
  PRIVATE_LINKS nlohmann_json::nlohmann_json fmt::fmt)
