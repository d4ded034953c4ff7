// SPDX-License-Identifier: Apache-2.0
// rigcal project, unproject, undistort: a calibration (result.json) used with
// exactly its own lens models (calib/apply; docs/using-a-calibration.md).

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <ostream>
#include <set>
#include <sstream>

#include "calib/apply/projection.h"
#include "calib/apply/undistort.h"
#include "calib/model/lens_models.h"
#include "calib/result/result.h"
#include "image/image_file.h"
#include "tools/rigcal/command.h"
#include "util/atomic_file.h"
#include "util/checked_file.h"

namespace rigcal::cli {
namespace {

// A CSV table of `columns` numbers per row (commas or blanks between them):
// empty lines and lines starting with '#' are skipped, and so is a first row
// that is not numbers (a header such as "x,y,z").
Expected<std::vector<double>> ReadNumberTable(const std::string& path, int columns) {
  const auto text = ReadFile(path, uint64_t{1} << 30);
  if (!text.ok()) return text.failure();
  std::vector<double> values;
  std::istringstream lines(*text);
  std::string line;
  int line_number = 0;
  bool first_row = true;
  while (std::getline(lines, line)) {
    ++line_number;
    for (char& c : line) {
      if (c == ',' || c == ';' || c == '\t' || c == '\r') c = ' ';
    }
    std::istringstream fields(line);
    std::vector<std::string> row;
    for (std::string field; fields >> field;) row.push_back(field);
    if (row.empty() || row.front().front() == '#') continue;
    std::vector<double> numbers;
    std::string bad;
    for (const std::string& field : row) {
      double v = 0.0;
      const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
      if (ec != std::errc() || end != field.data() + field.size()) {
        bad = field;
        break;
      }
      numbers.push_back(v);
    }
    const bool header = first_row && !bad.empty();
    first_row = false;
    if (header) continue;
    if (!bad.empty()) {
      return MakeError(fmt::format("{}:{}: '{}' is not a number", path, line_number, bad));
    }
    if (static_cast<int>(numbers.size()) != columns) {
      return MakeError(fmt::format("{}:{}: {} numbers, expected {}", path, line_number,
                                   numbers.size(), columns));
    }
    values.insert(values.end(), numbers.begin(), numbers.end());
  }
  return values;
}

// The camera `index` of the result at `path`, or a message for io.err.
Expected<ResultCamera> ReadResultCamera(const std::string& path, int index) {
  const auto result = ReadCalibrationResult(path);
  if (!result.ok()) return result.failure();
  if (const ResultCamera* camera = result->FindCamera(index)) return *camera;
  std::string indices;
  for (const ResultCamera& c : result->cameras) {
    indices += (indices.empty() ? "" : ", ") + std::to_string(c.index);
  }
  return MakeError(
      fmt::format("{}: no camera {} (the result has cameras {})", path, index, indices),
      kErrorInvalidOptions);
}

// Writes `text` to `out` (a file, atomically) or to io.out when `out` is empty.
int WriteTable(const std::string& command, const std::string& out, const std::string& text, Io io) {
  if (out.empty()) {
    io.out << text;
    return kExitOk;
  }
  if (const Status s = WriteFileAtomically(out, text); !s.ok()) {
    io.err << "rigcal " << command << ": " << s.error() << '\n';
    return kExitFailed;
  }
  return kExitOk;
}

struct TableCommand {
  std::string result_path, input, out, frame_name = "opencv";
  int camera = 0;
};

// The options project and unproject share; the input's meaning is theirs.
void AddTableOptions(CLI::App& app, TableCommand* c, const std::string& input_help) {
  app.add_option("result", c->result_path, "result.json of rigcal calibrate")->required();
  app.add_option("input", c->input, input_help)->required();
  app.add_option("--camera", c->camera, "camera index")->required();
  app.add_option("--frame", c->frame_name,
                 "opencv (x right, y down, z forward, as the exports) or rigcal (x right, y up, "
                 "z towards the viewer; docs/camera-model.md)")
      ->check(CLI::IsMember({"opencv", "rigcal"}))
      ->capture_default_str();
  app.add_option("--out", c->out, "CSV file to write (default: stdout)");
}

// Reads the camera and the input table; kExitOk or the exit code, said.
int ReadTableInputs(const std::string& command, const TableCommand& c, int columns, Io io,
                    ResultCamera* camera, std::vector<double>* values) {
  if (const Status s =
          RefuseOutputOverInput("--out", c.out, {{"result", c.result_path}, {"input", c.input}});
      !s.ok()) {
    io.err << "rigcal " << command << ": " << s.error() << '\n';
    return kExitUsage;
  }
  auto read_camera = ReadResultCamera(c.result_path, c.camera);
  if (!read_camera.ok()) {
    io.err << "rigcal " << command << ": " << read_camera.error() << '\n';
    return read_camera.error_code() == kErrorInvalidOptions ? kExitUsage : kExitFailed;
  }
  auto table = ReadNumberTable(c.input, columns);
  if (!table.ok()) {
    io.err << "rigcal " << command << ": " << table.error() << '\n';
    return kExitFailed;
  }
  *camera = std::move(*read_camera);
  *values = std::move(*table);
  return kExitOk;
}

void WarnOutside(const std::string& command, size_t done, size_t n, const ResultCamera& camera,
                 const char* what, Io io) {
  if (done == n) return;
  io.err << fmt::format(
      "rigcal {}: warning: {} of {} {} outside camera {}'s {} model's domain (written as nan)\n",
      command, n - done, n, what, camera.index, LensModelName(camera.interior.model));
}

}  // namespace

namespace {

// What project and unproject differ in: the input's and the output's
// columns, and the library function between them.
struct TableTransform {
  const char* command;
  const char* description;
  const char* input_help;
  int in_columns;
  int out_columns;
  const char* header;  // the output's first line
  const char* number;  // one output value
  const char* what;    // the input rows, for the warning
  size_t (*apply)(const ResultCamera&, PointFrame, const double*, size_t, double*);
};

int RunTableCommand(const TableTransform& t, const std::vector<std::string>& args, Io io) {
  CLI::App app(t.description, t.command);
  TableCommand c;
  AddTableOptions(app, &c, t.input_help);
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  ResultCamera camera;
  std::vector<double> in;
  if (const int r = ReadTableInputs(t.command, c, t.in_columns, io, &camera, &in); r != kExitOk) {
    return r;
  }
  const size_t n = in.size() / static_cast<size_t>(t.in_columns);
  std::vector<double> out(static_cast<size_t>(t.out_columns) * n);
  const size_t done = t.apply(camera, *ParsePointFrame(c.frame_name), in.data(), n, out.data());
  std::string text = std::string(t.header) + "\n";
  for (size_t k = 0; k < out.size(); ++k) {
    text += fmt::format(fmt::runtime(t.number), out[k]);
    text += (k + 1) % static_cast<size_t>(t.out_columns) == 0 ? '\n' : ',';
  }
  WarnOutside(t.command, done, n, camera, t.what, io);
  return WriteTable(t.command, c.out, text, io);
}

}  // namespace

int RunProjectCommand(const std::vector<std::string>& args, Io io) {
  return RunTableCommand(
      {"project",
       "Projects points of the master camera's frame (mm; CSV x,y,z per line) into a camera of "
       "a calibration, with exactly its lens model: writes col,row per point (pixels, (0,0) the "
       "centre of the top-left pixel), nan,nan for a point outside the model's domain.",
       "CSV of points x,y,z in mm, in the master camera's frame", 3, 2, "col,row", "{:.9f}",
       "points", &ProjectPoints},
      args, io);
}

int RunUnprojectCommand(const std::vector<std::string>& args, Io io) {
  return RunTableCommand(
      {"unproject",
       "Unprojects pixels of a camera of a calibration (CSV col,row per line; (0,0) the centre "
       "of the top-left pixel) to unit rays in the camera's own frame, with exactly its lens "
       "model: writes x,y,z per pixel, nan,nan,nan outside the model's domain.",
       "CSV of pixels col,row", 2, 3, "x,y,z", "{:.12f}", "pixels", &UnprojectPixels},
      args, io);
}

int RunUndistortCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Resamples images of a camera of a calibration to an ideal pinhole with exactly its lens "
      "model (bilinear; black where the pinhole sees beyond the lens). Writes each image under "
      "its own name into --out and the pinhole's K into --out/pinhole.json.",
      "undistort");
  std::string result_path, out_dir, size;
  std::vector<std::string> images;
  int camera_index = 0;
  UndistortOptions options;
  app.add_option("result", result_path, "result.json of rigcal calibrate")->required();
  app.add_option("images", images, "images of the camera (JPEG, PNG, PGM)")->required();
  app.add_option("--camera", camera_index, "camera index")->required();
  app.add_option("--out", out_dir, "folder to write the undistorted images to")->required();
  app.add_option("--fov", options.fov_deg,
                 "the pinhole's horizontal field of view in degrees, for wide and fisheye lenses "
                 "(default: the camera's own principal distance)");
  app.add_option("--size", size, "the pinhole's image size WxH (default: the camera's)");
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  if (!size.empty() && std::sscanf(size.c_str(), "%dx%d", &options.width, &options.height) != 2) {
    io.err << "rigcal undistort: --size '" << size << "' is not WxH\n";
    return kExitUsage;
  }
  if (const Status s = options.Validate(); !s.ok()) {
    io.err << "rigcal undistort: " << s.error() << '\n';
    return kExitUsage;
  }
  const auto camera = ReadResultCamera(result_path, camera_index);
  if (!camera.ok()) {
    io.err << "rigcal undistort: " << camera.error() << '\n';
    return camera.error_code() == kErrorInvalidOptions ? kExitUsage : kExitFailed;
  }
  const auto pinhole = UndistortedPinhole(*camera, options);
  if (!pinhole.ok()) {
    io.err << "rigcal undistort: " << pinhole.error() << '\n';
    return kExitFailed;
  }
  const std::filesystem::path dir(out_dir);
  for (const std::string& image : images) {
    if (std::filesystem::weakly_canonical(std::filesystem::path(image).parent_path()) ==
        std::filesystem::weakly_canonical(dir)) {
      io.err << "rigcal undistort: --out " << out_dir << " holds " << image
             << ", which would be replaced\n";
      return kExitUsage;
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    io.err << "rigcal undistort: --out " << out_dir << ": " << ec.message() << '\n';
    return kExitFailed;
  }
  // Each image under its own name; where names repeat (cam1.png of every
  // epoch), under its folder's and its own (e0001_cam1.png). All named
  // before any is written.
  std::map<std::string, int> name_count;
  for (const std::string& image : images) {
    ++name_count[std::filesystem::path(image).filename().string()];
  }
  std::vector<std::filesystem::path> names;
  std::set<std::filesystem::path> taken;
  for (const std::string& image : images) {
    std::filesystem::path name = std::filesystem::path(image).filename();
    if (name_count[name.string()] > 1) {
      name =
          std::filesystem::absolute(image).parent_path().filename().string() + "_" + name.string();
    }
    if (!taken.insert(name).second) {
      io.err << "rigcal undistort: " << image << ": another image is written as " << (dir / name)
             << " already; undistort them into separate folders\n";
      return kExitUsage;
    }
    names.push_back(name);
  }
  const PixelMap map = MakePixelMap(*camera, *pinhole);
  const ImageLimits limits;
  for (size_t i = 0; i < images.size(); ++i) {
    const std::string& image = images[i];
    // Read once; decoded strictly first (a damaged file is refused with its
    // reason), then in its own colours.
    const auto bytes = ReadFile(image, limits.max_file_bytes());
    if (!bytes.ok()) {
      io.err << "rigcal undistort: " << bytes.error() << '\n';
      return kExitFailed;
    }
    const std::span<const uint8_t> data(reinterpret_cast<const uint8_t*>(bytes->data()),
                                        bytes->size());
    const auto grey = DecodeGreyImage(data, image, limits);
    if (!grey.ok()) {
      io.err << "rigcal undistort: " << grey.error() << '\n';
      return kExitFailed;
    }
    cv::Mat source = cv::imdecode(
        cv::Mat(1, static_cast<int>(data.size()), CV_8UC1, const_cast<uint8_t*>(data.data())),
        cv::IMREAD_UNCHANGED);
    if (source.empty() || source.depth() != CV_8U) source = *grey;
    if (const Status s = CheckCalibratedSize(*camera, source.cols, source.rows); !s.ok()) {
      io.err << "rigcal undistort: " << image << ": " << s.error() << '\n';
      return kExitFailed;
    }
    std::filesystem::path name = names[i];
    if (name.extension() == ".pgm" && source.channels() != 1) name.replace_extension(".png");
    std::vector<uint8_t> encoded;
    if (!cv::imencode(name.extension().string(), RemapImage(source, map), encoded,
                      {cv::IMWRITE_JPEG_QUALITY, 95})) {
      io.err << "rigcal undistort: " << image << ": cannot encode the undistorted image\n";
      return kExitFailed;
    }
    if (const Status s = WriteFileAtomically(
            dir / name,
            std::span(reinterpret_cast<const std::byte*>(encoded.data()), encoded.size()));
        !s.ok()) {
      io.err << "rigcal undistort: " << s.error() << '\n';
      return kExitFailed;
    }
  }
  const nlohmann::json k = {{"camera", camera->index},   {"width", pinhole->width},
                            {"height", pinhole->height}, {"fx", pinhole->fx},
                            {"fy", pinhole->fy},         {"cx", pinhole->cx},
                            {"cy", pinhole->cy}};
  if (const Status s = WriteFileAtomically(dir / "pinhole.json", k.dump(2) + "\n"); !s.ok()) {
    io.err << "rigcal undistort: " << s.error() << '\n';
    return kExitFailed;
  }
  io.out << fmt::format(
      "undistorted {} image(s) of camera {} ({}) to a {}x{} pinhole, f {:.3f} px, in {}\n",
      images.size(), camera->index, LensModelName(camera->interior.model), pinhole->width,
      pinhole->height, pinhole->fx, out_dir);
  return kExitOk;
}

}  // namespace rigcal::cli
