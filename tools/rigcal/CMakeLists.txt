# SPDX-License-Identifier: Apache-2.0
rigcal_library(rigcal_cli
  SOURCES capture_command.cpp command.cpp compare_command.cpp daemon_commands.cpp decode_command.cpp
    demo_command.cpp live_view.cpp web_command.cpp
    field_capture_command.cpp field_command.cpp field_layout_command.cpp sim_commands.cpp target_command.cpp
  PUBLIC_LINKS rigcal_field
  PRIVATE_LINKS rigcal_sim rigcal_target rigcal_board rigcal_result rigcal_capture_mock rigcal_capture_backends rigcal_engine
    rigcal_virtual_rig rigcal_demo
    rigcal_decode rigcal_image rigcal_web rigcal_help CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt opencv_imgcodecs)
target_compile_definitions(rigcal_cli PRIVATE RIGCAL_VERSION="${PROJECT_VERSION}")

add_executable(rigcal main.cpp)
target_link_libraries(rigcal PRIVATE rigcal_cli)
rigcal_target_defaults(rigcal)

# rigcal calibrate.
target_sources(rigcal_cli PRIVATE calibrate_command.cpp)
target_link_libraries(rigcal_cli PRIVATE rigcal_chain rigcal_ingest rigcal_decode)

# rigcal export.
target_sources(rigcal_cli PRIVATE export_command.cpp)
target_link_libraries(rigcal_cli PRIVATE rigcal_export)
rigcal_install_program(rigcal)
# rigcal report.
target_sources(rigcal_cli PRIVATE report_command.cpp)
target_link_libraries(rigcal_cli PRIVATE rigcal_report)
# rigcal project, unproject, undistort.
target_sources(rigcal_cli PRIVATE apply_commands.cpp)
target_link_libraries(rigcal_cli PRIVATE rigcal_apply)
