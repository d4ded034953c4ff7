# The printed targets of markers.md: marker shapes and printable sheets.
rigcal_library(rigcal_target
  SOURCES marker_geometry.cpp
  PUBLIC_LINKS Eigen3::Eigen)
