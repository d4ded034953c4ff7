# SPDX-License-Identifier: Apache-2.0
# The Python module's tests (pytest, Debian's python3 and python3-pytest),
# importing rigcal from the build tree and comparing with the rigcal program.
add_test(NAME python_module
  COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_module PROPERTIES TIMEOUT 900 COST 40
  ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;RIGCAL_EXE=$<TARGET_FILE:rigcal>;OMP_NUM_THREADS=1")
# The projection benchmark (bench/python) runs, on a few points: its figures
# are read from a run by hand (docs/development.md), never asserted.
add_test(NAME python_project_bench_runs
  COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/bench/python/project_bench.py --points 2000 --repeat 1)
set_tests_properties(python_project_bench_runs PROPERTIES TIMEOUT 120
  ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python")
