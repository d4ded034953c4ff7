add_subdirectory(daemon)
add_subdirectory(virtual_rig)
add_subdirectory(rigcal)
