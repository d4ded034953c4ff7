# SPDX-License-Identifier: Apache-2.0
rigcal_test(image_test
  SOURCES image_file_test.cpp
  LINKS rigcal_image opencv_imgcodecs ZLIB::ZLIB)
