# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_model_test
  SOURCES camera_model_test.cpp rotation_test.cpp rig_test.cpp autodiff_test.cpp
  LINKS rigcal_model)

rigcal_test(calib_model_lens_test
  SOURCES lens_models_test.cpp
  LINKS rigcal_model opencv_calib3d)
