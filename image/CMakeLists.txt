# SPDX-License-Identifier: Apache-2.0
# Image codecs shared by capture/ (MJPEG frames) and calib/ (stored epoch
# images): libturbojpeg, libpng and PGM behind integrity checks and a pixel
# limit; strict about damaged data.
rigcal_library(rigcal_image
  SOURCES jpeg.cpp image_file.cpp
  PUBLIC_LINKS rigcal_util opencv_core
  PRIVATE_LINKS libjpeg-turbo::turbojpeg PNG::PNG)
