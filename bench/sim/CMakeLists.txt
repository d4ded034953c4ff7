# SPDX-License-Identifier: Apache-2.0
add_executable(bench_sim render_bench.cpp)
target_link_libraries(bench_sim PRIVATE rigcal_sim benchmark::benchmark)
rigcal_target_defaults(bench_sim)
