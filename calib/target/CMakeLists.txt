# SPDX-License-Identifier: Apache-2.0
# The printed targets of docs/markers.md: marker shapes and printable sheets.
rigcal_library(rigcal_target
  SOURCES marker_geometry.cpp sheet.cpp tiling.cpp
  PUBLIC_LINKS rigcal_field rigcal_util Eigen3::Eigen
  PRIVATE_LINKS rigcal_svg fmt::fmt)
# The renderer of calib/sim asks these shapes about every pixel near a
# marker; keep them fast in Debug and sanitizer builds too.
set_source_files_properties(marker_geometry.cpp PROPERTIES COMPILE_OPTIONS "-O2")
