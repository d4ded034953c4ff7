# SPDX-License-Identifier: Apache-2.0
# The adjustment: initialisation (DLT, homographies, resection, rotation
# averaging), methods A and B on Ceres, precision, check points, batches.
rigcal_library(rigcal_adjust
  SOURCES dlt.cpp rotation_average.cpp initialise.cpp adjustment.cpp adjustment_problem.cpp
    adjustment_collect.cpp check_points.cpp free_network.cpp calibrate.cpp camera_options.cpp model_comparison.cpp
    quiet_logging.cpp unsurveyed_start.cpp holdout.cpp
    solver_options.cpp
  PUBLIC_LINKS rigcal_observations rigcal_model rigcal_field rigcal_util Eigen3::Eigen
    Ceres::ceres
  PRIVATE_LINKS opencv_core opencv_calib3d fmt::fmt glog::glog)
