# SPDX-License-Identifier: Apache-2.0
add_executable(bench_capture capture_bench.cpp)
target_link_libraries(bench_capture PRIVATE rigcal_capture_mock benchmark::benchmark)
rigcal_target_defaults(bench_capture)
