# SPDX-License-Identifier: Apache-2.0
# Every dependency comes from a Debian 12 package (scripts/install-deps.sh).
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(libjpeg-turbo REQUIRED)   # libjpeg-turbo::turbojpeg
find_package(ZLIB REQUIRED)            # crc32 for crafted PNGs in tests
find_package(OpenSSL REQUIRED)         # base64 (util/)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # the field web page
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)  # rigcald's INI config (engine/)
find_package(PNG REQUIRED)             # PNG::PNG, with its error callbacks and user limits (image/)

if(RIGCAL_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(RIGCAL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# Optional: each switches its feature on when found.
pkg_check_modules(SYSTEMD IMPORTED_TARGET libsystemd)
pkg_check_modules(LIBCAMERA IMPORTED_TARGET libcamera)
find_package(OpenCV QUIET COMPONENTS aruco)
set(RIGCAL_HAVE_ARUCO ${opencv_aruco_FOUND})

message(STATUS "rigcal: libsystemd ${SYSTEMD_FOUND}, libcamera ${LIBCAMERA_FOUND}, OpenCV aruco ${RIGCAL_HAVE_ARUCO}")

# The Python module (python/): pybind11 for Debian's python3, not one that
# comes earlier on PATH (python3-mrcal and python3-opencv are packaged for it).
if(RIGCAL_BUILD_PYTHON)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the module is built for")
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG REQUIRED)
endif()
