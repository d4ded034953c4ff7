#include <CLI/CLI.hpp>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <ostream>

#include "calib/decode/detect.h"
#include "calib/decode/too_small.h"
#include "calib/field/field.h"
#include "image/image_file.h"
#include "tools/rigcal/command.h"

namespace rigcal::cli {

int RunDecodeCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Finds, measures and labels the markers of a field in images; prints the detections as "
      "JSON (rigcal.detections/1) on stdout.",
      "decode");
  std::string field_path, overlay_dir, mode = "grid";
  std::vector<std::string> images;
  uint64_t max_image_pixels = kDefaultMaxImagePixels;
  app.add_option("--field", field_path, "field.csv")->required();
  app.add_option("--max-image-pixels", max_image_pixels,
                 "refuse images whose header declares more pixels (checked before decoding)")
      ->default_val(kDefaultMaxImagePixels)
      ->check(CLI::PositiveNumber);
  app.add_option("--overlay", overlay_dir,
                 "write a copy of each image with outlines, centres and codes drawn into DIR");
  app.add_option("--label-mode", mode,
                 "grid: grid growing + resection + guided matching; two-step: the paper's rule")
      ->check(CLI::IsMember({"grid", "two-step"}));
  app.add_option("IMAGE", images, "8-bit gray or colour images")->required();
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;

  const auto field = ReadFieldFile(field_path);
  if (!field.ok()) {
    io.err << field.error() << '\n';
    return kExitFailed;
  }
  DecodeOptions options;
  options.label_mode = mode == "two-step" ? LabelMode::kTwoStep : LabelMode::kGridAndResection;
  if (!overlay_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(overlay_dir, ec);
    if (ec) {
      io.err << overlay_dir << ": cannot create directory: " << ec.message() << '\n';
      return kExitFailed;
    }
  }
  Detections all;
  for (const std::string& path : images) {
    const Expected<cv::Mat> read = ReadGreyImage(path, ImageLimits{max_image_pixels});
    if (!read.ok()) {
      io.err << read.error() << '\n';
      return kExitFailed;
    }
    const cv::Mat& image = *read;
    auto detections = DetectMarkers(image, *field, options);
    if (!detections.ok()) {
      io.err << path << ": " << detections.error() << '\n';
      return kExitFailed;
    }
    detections->image = path;
    if (const std::string small = TooSmallWarning(*detections); !small.empty())
      io.err << "warning: " << path << ": " << small << '\n';
    if (!overlay_dir.empty()) {
      const std::filesystem::path out =
          std::filesystem::path(overlay_dir) /
          (std::filesystem::path(path).stem().string() + ".overlay.png");
      bool written = false;
      try {
        written = cv::imwrite(out.string(), DrawDetections(image, *detections));
      } catch (const cv::Exception&) {
        written = false;
      }
      if (!written) {
        io.err << out.string() << ": cannot write overlay\n";
        return kExitFailed;
      }
    }
    all.images.push_back(std::move(*detections));
  }
  io.out << FormatDetections(all);
  return kExitOk;
}

}  // namespace rigcal::cli
