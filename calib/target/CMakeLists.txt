# The printed targets of markers.md: marker shapes and printable sheets.
rigcal_library(rigcal_target
  SOURCES marker_geometry.cpp sheet.cpp
  PUBLIC_LINKS rigcal_field rigcal_util Eigen3::Eigen
  PRIVATE_LINKS fmt::fmt)
