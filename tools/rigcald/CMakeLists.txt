add_executable(rigcald main.cpp)
target_link_libraries(rigcald PRIVATE rigcal_daemon rigcal_virtual_rig CLI11::CLI11 Threads::Threads)
target_compile_definitions(rigcald PRIVATE RIGCAL_VERSION="${PROJECT_VERSION}")
rigcal_target_defaults(rigcald)
