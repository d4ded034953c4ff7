# SPDX-License-Identifier: Apache-2.0
if(TARGET opencv_aruco)
  add_executable(decode_bench decode_bench.cpp)
  target_link_libraries(decode_bench PRIVATE rigcal_decode rigcal_sim opencv_imgproc opencv_aruco
                        benchmark::benchmark)
  target_include_directories(decode_bench PRIVATE ${PROJECT_SOURCE_DIR})
  rigcal_target_defaults(decode_bench)
endif()
