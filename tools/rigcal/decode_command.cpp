// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <ostream>

#include "calib/decode/detect.h"
#include "calib/decode/too_small.h"
#include "calib/field/field.h"
#include "image/image_file.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/option_checks.h"

namespace rigcal::cli {
namespace {

namespace fs = std::filesystem;

bool IsImageName(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".pgm";
}

// IMAGE arguments -> image files: a directory stands for the images in it and
// in its sub-folders (an epoch session), sorted by path; files are taken as
// given. False with one line on err when a directory cannot be read or holds
// no image.
bool ExpandImages(const std::vector<std::string>& args, std::vector<std::string>* images, Io io) {
  for (const std::string& arg : args) {
    std::error_code ec;
    if (!fs::is_directory(arg, ec)) {
      images->push_back(arg);
      continue;
    }
    std::vector<std::string> found;
    for (auto it = fs::recursive_directory_iterator(arg, ec); !ec && it != fs::end(it);
         it.increment(ec)) {
      if (it->is_regular_file(ec) && IsImageName(it->path())) found.push_back(it->path().string());
    }
    if (ec) {
      io.err << arg << ": cannot read the directory: " << ec.message() << '\n';
      return false;
    }
    if (found.empty()) {
      io.err << arg << ": a directory with no .jpg, .png or .pgm image in it or below\n";
      return false;
    }
    std::sort(found.begin(), found.end());
    images->insert(images->end(), found.begin(), found.end());
  }
  return true;
}

// The deepest directory holding every image: overlays mirror the images'
// paths below it, so images of the same name in different epochs keep
// apart.
fs::path CommonDirectory(const std::vector<std::string>& images) {
  std::optional<fs::path> common;
  for (const std::string& image : images) {
    const fs::path dir = fs::absolute(image).lexically_normal().parent_path();
    if (!common) {
      common = dir;
      continue;
    }
    fs::path shared;
    auto a = common->begin(), b = dir.begin();
    for (; a != common->end() && b != dir.end() && *a == *b; ++a, ++b) shared /= *a;
    common = shared;
  }
  return common.value_or(fs::path());
}

}  // namespace

int RunDecodeCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Finds, measures and labels the markers of a field in images; prints the detections as "
      "JSON (rigcal.detections/1) on stdout. Without --field, markers are found and coded "
      "markers' internal codes read, but nothing is labelled (every marker is 'unlabelled'): "
      "enough to check what each camera sees before the field is surveyed. An unsurveyed field "
      "(plane rows: nominal u, v per plane) labels each plane on its own, from its coded "
      "markers and grid against its nominal layout; free coded markers by their code alone.",
      "decode");
  std::string field_path, overlay_dir, mode = "grid";
  std::vector<std::string> inputs;
  uint64_t max_image_pixels = kDefaultMaxImagePixels;
  app.add_option(
      "--field", field_path,
      "field.csv to label the markers against, surveyed or with plane rows (default: none, "
      "label nothing)");
  app.add_option("--max-image-pixels", max_image_pixels,
                 "refuse images whose header declares more pixels (checked before decoding)")
      ->default_val(kDefaultMaxImagePixels)
      ->check(Within(1, 1e12));
  app.add_option("--overlay", overlay_dir,
                 "write a copy of each image with outlines, centres, codes and a legend drawn into "
                 "DIR, as DIR/<the image's path below the images' common folder>.overlay.png "
                 "(default: none)");
  app.add_option("--label-mode", mode,
                 "grid: grid growing + resection + guided matching; two-step: the paper's rule")
      ->check(CLI::IsMember({"grid", "two-step"}))
      ->capture_default_str();
  app.add_option("IMAGE", inputs,
                 "8-bit gray or colour JPEG, PNG or PGM images, or directories (their images and "
                 "those below, sorted by path)")
      ->required();
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;

  std::optional<Field> field;
  if (!field_path.empty()) {
    auto read = ReadFieldFile(field_path);
    if (!read.ok()) {
      io.err << read.error() << '\n';
      return kExitFailed;
    }
    field = std::move(read).value();
  }
  std::vector<std::string> images;
  if (!ExpandImages(inputs, &images, io)) return kExitFailed;
  DecodeOptions options;
  options.label_mode = mode == "two-step" ? LabelMode::kTwoStep : LabelMode::kGridAndResection;
  const fs::path common = CommonDirectory(images);
  if (!overlay_dir.empty()) {
    std::error_code ec;
    fs::create_directories(overlay_dir, ec);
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
    auto detections =
        field ? DetectMarkers(image, *field, options) : DetectMarkersWithoutField(image, options);
    if (!detections.ok()) {
      io.err << path << ": " << detections.error() << '\n';
      return kExitFailed;
    }
    detections->image = path;
    if (const std::string small = TooSmallWarning(*detections); !small.empty())
      io.err << "warning: " << path << ": " << small << '\n';
    if (!overlay_dir.empty()) {
      fs::path relative = fs::absolute(path).lexically_normal().lexically_relative(common);
      relative.replace_extension(".overlay.png");
      const fs::path out = fs::path(overlay_dir) / relative;
      std::error_code ec;
      fs::create_directories(out.parent_path(), ec);
      bool written = false;
      try {
        written =
            !ec && cv::imwrite(out.string(), DrawDetections(image, *detections, /*legend=*/true));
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
