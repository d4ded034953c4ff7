# SPDX-License-Identifier: Apache-2.0
# Synthetic fields, rigs, networks and rendered epochs with ground truth.
rigcal_library(rigcal_sim
  SOURCES field_generator.cpp rig_generator.cpp network_generator.cpp scene.cpp renderer.cpp dataset.cpp
    hard_views.cpp board_scene.cpp unsurveyed.cpp
  PUBLIC_LINKS rigcal_field rigcal_model rigcal_target rigcal_util Eigen3::Eigen opencv_core
    nlohmann_json::nlohmann_json
  PRIVATE_LINKS rigcal_epoch fmt::fmt opencv_imgproc opencv_imgcodecs)
# The renderer's per-pixel loop and the visibility tests run in every
# simulated test; without optimisation (Debug, the asan preset) their Eigen
# small-vector code is some 30x slower. Sanitizer instrumentation stays on.
set_source_files_properties(renderer.cpp scene.cpp board_scene.cpp PROPERTIES COMPILE_OPTIONS "-O2")
