add_subdirectory(rigcal)
