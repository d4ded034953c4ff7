add_subdirectory(daemon)
add_subdirectory(virtual_rig)
add_subdirectory(rigcald)
add_subdirectory(rigcal)
