# SPDX-License-Identifier: Apache-2.0
# What every calibration module consumes: labelled image points per camera and
# epoch, the control points they refer to, each camera's image geometry.
rigcal_library(rigcal_observations
  SOURCES observations.cpp
  PUBLIC_LINKS rigcal_model rigcal_field Eigen3::Eigen)
