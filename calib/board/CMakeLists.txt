# SPDX-License-Identifier: Apache-2.0
# Planar chessboard targets: board spec, board frame control points, OpenCV corners.
rigcal_library(rigcal_board
  SOURCES board.cpp
  PUBLIC_LINKS rigcal_observations opencv_core
  PRIVATE_LINKS opencv_imgproc opencv_calib3d)
