add_executable(bench_daemon daemon_bench.cpp)
target_link_libraries(bench_daemon PRIVATE rigcal_daemon rigcal_virtual_rig
                      nlohmann_json::nlohmann_json benchmark::benchmark)
rigcal_target_defaults(bench_daemon)
