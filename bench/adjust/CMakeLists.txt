# SPDX-License-Identifier: Apache-2.0
add_executable(adjust_bench adjust_bench.cpp)
target_link_libraries(adjust_bench PRIVATE rigcal_adjust rigcal_sim opencv_calib3d benchmark::benchmark)
rigcal_target_defaults(adjust_bench)

add_executable(lens_models_bench lens_models_bench.cpp)
target_link_libraries(lens_models_bench PRIVATE rigcal_adjust rigcal_sim benchmark::benchmark)
rigcal_target_defaults(lens_models_bench)

add_executable(self_calibration_bench self_calibration_bench.cpp)
target_link_libraries(self_calibration_bench PRIVATE rigcal_adjust rigcal_sim rigcal_result
                      benchmark::benchmark)
rigcal_target_defaults(self_calibration_bench)
