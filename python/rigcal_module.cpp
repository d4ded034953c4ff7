// SPDX-License-Identifier: Apache-2.0
// The extension _rigcal of the Python package rigcal (docs/python.md): the C++
// reader of result.json, calib/apply's projection, unprojection,
// undistortion and rectification, the decoder and the command line, on NumPy
// arrays. rigcal/__init__.py adds what is plain Python (calibrate's keyword
// arguments).
//
// Every error is rigcal.Error carrying the C++ one-line message. Loops over
// points run without the GIL.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "calib/apply/projection.h"
#include "calib/apply/undistort.h"
#include "calib/decode/detect.h"
#include "calib/field/field.h"
#include "calib/model/lens_models.h"
#include "calib/result/result.h"
#include "tools/rigcal/command.h"

namespace py = pybind11;

namespace rigcal {
namespace {

// rigcal.Error: a RuntimeError with the one-line message.
class PythonError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

template <typename T>
T Take(Expected<T> value) {
  if (!value.ok()) throw PythonError(value.error());
  return std::move(*value);
}

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ByteArray = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

// An n × `columns` array (or one row of `columns`): its row count.
size_t Rows(const DoubleArray& a, int columns, const char* what) {
  if (a.ndim() == 1 && a.shape(0) == columns) return 1;
  if (a.ndim() == 2 && a.shape(1) == columns) return static_cast<size_t>(a.shape(0));
  throw PythonError(
      std::string(what) + " must be an N x " + std::to_string(columns) + " array (or one row of " +
      std::to_string(columns) + "), not of shape " +
      py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))
          .cast<std::string>());
}

DoubleArray Shaped(size_t n, int columns, bool single) {
  if (single) return DoubleArray(std::vector<py::ssize_t>{columns});
  return DoubleArray(std::vector<py::ssize_t>{static_cast<py::ssize_t>(n), columns});
}

PointFrame Frame(const std::string& name) {
  const auto frame = ParsePointFrame(name);
  if (!frame) throw PythonError("frame '" + name + "' is neither 'opencv' nor 'rigcal'");
  return *frame;
}

template <typename Matrix>
py::array_t<double> ToNumpy(const Matrix& m) {
  py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  auto r = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) r(i, j) = m(i, j);
  }
  return a;
}

py::array_t<double> VectorToNumpy(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  auto r = a.mutable_unchecked<1>();
  for (int i = 0; i < 3; ++i) r(i) = v[i];
  return a;
}

py::object JsonTextToPython(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

py::object JsonToPython(const nlohmann::json& json) { return JsonTextToPython(json.dump()); }

// A 2-D (grey) or 3-D (channels last) 8-bit image as a cv::Mat over its data.
cv::Mat ImageView(const ByteArray& image) {
  if (image.ndim() == 2) {
    return cv::Mat(static_cast<int>(image.shape(0)), static_cast<int>(image.shape(1)), CV_8UC1,
                   const_cast<uint8_t*>(image.data()));
  }
  if (image.ndim() == 3 && image.shape(2) >= 1 && image.shape(2) <= 4) {
    return cv::Mat(static_cast<int>(image.shape(0)), static_cast<int>(image.shape(1)),
                   CV_8UC(static_cast<int>(image.shape(2))), const_cast<uint8_t*>(image.data()));
  }
  throw PythonError("an image must be an 8-bit H x W or H x W x C array (C 1 to 4)");
}

ByteArray ImageToNumpy(const cv::Mat& image) {
  std::vector<py::ssize_t> shape = {image.rows, image.cols};
  if (image.channels() > 1) shape.push_back(image.channels());
  ByteArray out(shape);
  const size_t row_bytes = static_cast<size_t>(image.cols) * image.elemSize();
  for (int r = 0; r < image.rows; ++r) {
    std::memcpy(out.mutable_data() + r * row_bytes, image.ptr(r), row_bytes);
  }
  return out;
}

py::array_t<float> MapToNumpy(const cv::Mat& map) {
  py::array_t<float> out({map.rows, map.cols});
  for (int r = 0; r < map.rows; ++r) {
    std::memcpy(out.mutable_data() + static_cast<size_t>(r) * map.cols, map.ptr<float>(r),
                sizeof(float) * map.cols);
  }
  return out;
}

UndistortOptions Options(double fov_deg, const std::optional<std::pair<int, int>>& size) {
  UndistortOptions options;
  options.fov_deg = fov_deg;
  if (size) {
    options.width = size->first;
    options.height = size->second;
  }
  if (Status s = options.Validate(); !s.ok()) throw PythonError(s.error());
  return options;
}

// n x `in_columns` -> n x `out_columns` through calib/apply's `apply`,
// without the GIL.
template <int in_columns, int out_columns>
DoubleArray Transform(size_t (*apply)(const ResultCamera&, PointFrame, const double*, size_t,
                                      double*),
                      const char* what, const ResultCamera& camera, const DoubleArray& in,
                      const std::string& frame) {
  const size_t n = Rows(in, in_columns, what);
  DoubleArray out = Shaped(n, out_columns, in.ndim() == 1);
  const PointFrame f = Frame(frame);
  const double* from = in.data();
  double* to = out.mutable_data();
  {
    py::gil_scoped_release released;
    apply(camera, f, from, n, to);
  }
  return out;
}

DoubleArray Project(const ResultCamera& camera, const DoubleArray& points,
                    const std::string& frame) {
  return Transform<3, 2>(&ProjectPoints, "points", camera, points, frame);
}

DoubleArray Unproject(const ResultCamera& camera, const DoubleArray& pixels,
                      const std::string& frame) {
  return Transform<2, 3>(&UnprojectPixels, "pixels", camera, pixels, frame);
}

py::dict PinholeDict(const IdealPinhole& p) {
  py::dict d;
  d["K"] = ToNumpy(p.K());
  d["size"] = py::make_tuple(p.width, p.height);
  return d;
}

py::tuple UndistortMap(const ResultCamera& camera, double fov_deg,
                       const std::optional<std::pair<int, int>>& size) {
  const IdealPinhole pinhole = Take(UndistortedPinhole(camera, Options(fov_deg, size)));
  PixelMap map;
  {
    py::gil_scoped_release released;
    map = MakePixelMap(camera, pinhole);
  }
  return py::make_tuple(MapToNumpy(map.x), MapToNumpy(map.y), ToNumpy(pinhole.K()));
}

ByteArray Undistort(const ByteArray& image, const ResultCamera& camera, double fov_deg,
                    const std::optional<std::pair<int, int>>& size) {
  const cv::Mat view = ImageView(image);
  if (Status s = CheckCalibratedSize(camera, view.cols, view.rows); !s.ok()) {
    throw PythonError("the image is " + s.error());
  }
  const IdealPinhole pinhole = Take(UndistortedPinhole(camera, Options(fov_deg, size)));
  cv::Mat out;
  {
    py::gil_scoped_release released;
    out = RemapImage(view, MakePixelMap(camera, pinhole));
  }
  return ImageToNumpy(out);
}

py::object Decode(const ByteArray& image, const std::optional<std::filesystem::path>& field_path,
                  const std::string& name) {
  const cv::Mat view = ImageView(image);
  std::optional<Field> field;
  if (field_path) field = Take(ReadFieldFile(*field_path));
  std::optional<Expected<ImageDetections>> found;
  {
    py::gil_scoped_release released;
    found = field ? DetectMarkers(view, *field) : DetectMarkersWithoutField(view);
  }
  Detections detections;
  detections.images.push_back(Take(std::move(*found)));
  detections.images.back().image = name;
  return JsonTextToPython(FormatDetections(detections))["images"].cast<py::list>()[0];
}

py::tuple RunCommandLine(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  int status = 0;
  {
    py::gil_scoped_release released;
    status = cli::RunRigcal(args, {out, err});
  }
  return py::make_tuple(status, out.str(), err.str());
}

std::string CameraRepr(const ResultCamera& c) {
  return "<rigcal.Camera " + std::to_string(c.index) + ": " +
         std::string(LensModelName(c.interior.model)) + ", " + std::to_string(c.geometry.width) +
         "x" + std::to_string(c.geometry.height) + ">";
}

}  // namespace
}  // namespace rigcal

PYBIND11_MODULE(_rigcal, m) {
  using namespace rigcal;
  m.doc() = "rigcal's C++ core (see the package rigcal)";
  py::register_exception<PythonError>(m, "Error", PyExc_RuntimeError);

  py::class_<ResultCamera>(m, "Camera",
                           "One calibrated camera of a result: its lens model and parameters, "
                           "its pose relative to the master, and its projection.")
      .def_readonly("index", &ResultCamera::index)
      .def_property_readonly(
          "model",
          [](const ResultCamera& c) { return std::string(LensModelName(c.interior.model)); })
      .def_property_readonly("param_names",
                             [](const ResultCamera& c) {
                               std::vector<std::string> names;
                               for (const auto n : InteriorParamNames(c.interior.model))
                                 names.emplace_back(n);
                               return names;
                             })
      .def_property_readonly("params",
                             [](const ResultCamera& c) {
                               return py::array_t<double>(c.interior.size(), c.interior.data());
                             })
      .def_property_readonly("sigma",
                             [](const ResultCamera& c) {
                               return py::array_t<double>(c.interior.size(),
                                                          c.interior_sigma.data());
                             })
      .def_property_readonly("interior",
                             [](const ResultCamera& c) {
                               py::dict d;
                               const auto names = InteriorParamNames(c.interior.model);
                               for (size_t k = 0; k < names.size(); ++k)
                                 d[py::str(std::string(names[k]))] =
                                     c.interior[static_cast<int>(k)];
                               return d;
                             })
      .def_property_readonly(
          "image_size",
          [](const ResultCamera& c) { return py::make_tuple(c.geometry.width, c.geometry.height); })
      .def_property_readonly("pixel_size_mm",
                             [](const ResultCamera& c) { return c.geometry.pixel_size_mm; })
      .def_property_readonly(
          "R", [](const ResultCamera& c) { return ToNumpy(c.r); },
          "master_from_cam rotation in rigcal's frames: P_master = R P + T")
      .def_property_readonly(
          "T", [](const ResultCamera& c) { return VectorToNumpy(c.t_mm); },
          "master_from_cam translation in rigcal's frames (mm)")
      .def_property_readonly(
          "R_cv",
          [](const ResultCamera& c) {
            return ToNumpy(CamFromMaster(c, PointFrame::kOpenCv).rotation);
          },
          "OpenCV's convention, as the exports: x_i = R_cv x_0 + t_cv")
      .def_property_readonly(
          "t_cv",
          [](const ResultCamera& c) {
            return VectorToNumpy(CamFromMaster(c, PointFrame::kOpenCv).translation);
          },
          "OpenCV's convention, as the exports: x_i = R_cv x_0 + t_cv (mm)")
      .def_property_readonly(
          "rms_px",
          [](const ResultCamera& c) { return py::make_tuple(c.rms_x_px, c.rms_y_px, c.rms_xy_px); })
      .def_readonly("observations", &ResultCamera::observations)
      .def("project", &Project, py::arg("points"), py::arg("frame") = "opencv",
           "Points of the master's frame (N x 3, mm) to pixels (N x 2, col row); NaN outside the "
           "lens model's domain. frame: 'opencv' (x right, y down, z forward) or 'rigcal'.")
      .def("unproject", &Unproject, py::arg("pixels"), py::arg("frame") = "opencv",
           "Pixels (N x 2) to unit rays (N x 3) in the camera's own frame; NaN outside the "
           "domain.")
      .def(
          "pinhole",
          [](const ResultCamera& c, double fov_deg, std::optional<std::pair<int, int>> size) {
            return PinholeDict(Take(UndistortedPinhole(c, Options(fov_deg, size))));
          },
          py::arg("fov_deg") = 0.0, py::arg("size") = py::none(),
          "The pinhole an undistortion resamples to: {'K': 3 x 3, 'size': (w, h)}.")
      .def("undistort_map", &UndistortMap, py::arg("fov_deg") = 0.0, py::arg("size") = py::none(),
           "(map_x, map_y, K): cv2.remap's maps from this camera's images to a pinhole "
           "(fov_deg 0: the camera's own principal distance), -1 beyond the lens.")
      .def("__repr__", &CameraRepr);

  py::class_<CalibrationResult>(m, "Calibration", py::dynamic_attr(),
                                "A calibration result (result.json).")
      .def_readonly("method", &CalibrationResult::method)
      .def_readonly("master", &CalibrationResult::master)
      .def_readonly("cameras", &CalibrationResult::cameras)
      .def(
          "camera",
          [](const CalibrationResult& r, int index) -> const ResultCamera& {
            if (const ResultCamera* c = r.FindCamera(index)) return *c;
            throw PythonError("no camera " + std::to_string(index) + " in the result");
          },
          py::return_value_policy::copy, py::arg("index"))
      .def_property_readonly("adjustment",
                             [](const CalibrationResult& r) {
                               return JsonToPython(CalibrationResultToJson(r)["adjustment"]);
                             })
      .def_property_readonly("check_points",
                             [](const CalibrationResult& r) {
                               return JsonToPython(CalibrationResultToJson(r)["check_points"]);
                             })
      .def("to_json",
           [](const CalibrationResult& r) { return JsonToPython(CalibrationResultToJson(r)); })
      .def("__repr__", [](const CalibrationResult& r) {
        return "<rigcal.Calibration: method " + r.method + ", " + std::to_string(r.cameras.size()) +
               " cameras, master " + std::to_string(r.master) + ">";
      });

  py::class_<StereoRectification>(m, "Rectification",
                                  "Two cameras rectified (OpenCV's stereoRectify on their "
                                  "pinholes): R1, R2, P1, P2, Q as OpenCV names them.")
      .def_property_readonly("R1", [](const StereoRectification& s) { return ToNumpy(s.r_a); })
      .def_property_readonly("R2", [](const StereoRectification& s) { return ToNumpy(s.r_b); })
      .def_property_readonly("P1", [](const StereoRectification& s) { return ToNumpy(s.p_a); })
      .def_property_readonly("P2", [](const StereoRectification& s) { return ToNumpy(s.p_b); })
      .def_property_readonly("Q", [](const StereoRectification& s) { return ToNumpy(s.q); })
      .def_property_readonly("size",
                             [](const StereoRectification& s) {
                               return py::make_tuple(s.pinhole.width, s.pinhole.height);
                             })
      .def_readonly("baseline_mm", &StereoRectification::baseline_mm)
      .def_property_readonly("map1",
                             [](const StereoRectification& s) {
                               return py::make_tuple(MapToNumpy(s.map_a.x), MapToNumpy(s.map_a.y));
                             })
      .def_property_readonly("map2",
                             [](const StereoRectification& s) {
                               return py::make_tuple(MapToNumpy(s.map_b.x), MapToNumpy(s.map_b.y));
                             })
      .def(
          "remap",
          [](const StereoRectification& s, const ByteArray& image_a, const ByteArray& image_b) {
            const cv::Mat a = ImageView(image_a), b = ImageView(image_b);
            return py::make_tuple(ImageToNumpy(RemapImage(a, s.map_a)),
                                  ImageToNumpy(RemapImage(b, s.map_b)));
          },
          py::arg("image1"), py::arg("image2"), "Both images rectified.");

  m.def(
      "load", [](const std::filesystem::path& path) { return Take(ReadCalibrationResult(path)); },
      py::arg("path"), "Reads result.json with the tools' own reader.");
  m.def("undistort", &Undistort, py::arg("image"), py::arg("camera"), py::arg("fov_deg") = 0.0,
        py::arg("size") = py::none(),
        "The image (H x W [x C], 8-bit) resampled to a pinhole with the camera's lens model.");
  m.def(
      "rectify",
      [](const ResultCamera& a, const ResultCamera& b, double fov_deg,
         std::optional<std::pair<int, int>> size) {
        return Take(RectifyStereoPair(a, b, Options(fov_deg, size)));
      },
      py::arg("camera1"), py::arg("camera2"), py::arg("fov_deg") = 0.0,
      py::arg("size") = py::none(), "A stereo pair of one result rectified.");
  m.def("decode", &Decode, py::arg("image"), py::arg("field") = py::none(),
        py::arg("name") = "image",
        "Finds, measures and labels the markers (docs/formats.md, the detections of one image).");
  m.def("_run", &RunCommandLine, py::arg("args"),
        "Runs `rigcal ARGS...` in this process: (exit status, stdout, stderr).");
  m.attr("lens_models") = [] {
    std::vector<std::string> names;
    ForEachLensModel([&]<typename M>(LensTag<M>) { names.emplace_back(M::kName); });
    return names;
  }();
}
