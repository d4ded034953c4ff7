# SPDX-License-Identifier: Apache-2.0
add_executable(bench_engine engine_bench.cpp)
target_link_libraries(bench_engine PRIVATE rigcal_engine rigcal_virtual_rig
                      nlohmann_json::nlohmann_json benchmark::benchmark)
rigcal_target_defaults(bench_engine)
