// SPDX-License-Identifier: Apache-2.0
#include "calib/epoch/epoch.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <map>
#include <nlohmann/json.hpp>
#include <system_error>

#include "util/atomic_file.h"
#include "util/escape.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Error KeyError(const fs::path& file, const std::string& key, const std::string& what) {
  return MakeError(EscapeControlBytes(fmt::format("{}: key '{}': {}", file.string(), key, what)));
}

}  // namespace

Status ApplyEpochMetadata(const fs::path& file, const std::string& text, Epoch* epoch) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    return MakeError(fmt::format("{}: not valid JSON (byte {})", file.string(), e.byte));
  } catch (const json::exception& e) {
    // A number beyond double's range (1e400) is an out_of_range, not a
    // parse_error: the epoch is as unreadable, not a reason to abort.
    return MakeError(fmt::format("{}: not valid JSON: {}", file.string(),
                                 e.id == 406 ? "a number is out of range" : e.what()));
  }
  if (!doc.is_object()) return MakeError(file.string() + ": not a JSON object");
  if (!doc.contains("format")) return KeyError(file, "format", "missing");
  if (!doc["format"].is_string() || doc["format"].get<std::string>() != kEpochFormat) {
    return KeyError(file, "format", fmt::format("must be \"{}\"", kEpochFormat));
  }
  if (doc.contains("id") && !doc["id"].is_string()) return KeyError(file, "id", "must be a string");
  if (!doc.contains("cameras")) return KeyError(file, "cameras", "missing");
  if (!doc["cameras"].is_array()) return KeyError(file, "cameras", "must be an array");

  std::map<int, size_t> seen;
  for (size_t i = 0; i < doc["cameras"].size(); ++i) {
    const json& cam = doc["cameras"][i];
    const std::string key = fmt::format("cameras[{}]", i);
    if (!cam.is_object()) return KeyError(file, key, "must be an object");
    if (!cam.contains("index") || !cam["index"].is_number_integer() ||
        cam["index"].get<int64_t>() < 0 || cam["index"].get<int64_t>() > 65535) {
      return KeyError(file, key + ".index", "must be an integer camera index >= 0");
    }
    const int index = cam["index"].get<int>();
    if (seen.count(index)) {
      return KeyError(
          file, key + ".index",
          fmt::format("camera {} is listed twice (also cameras[{}])", index, seen[index]));
    }
    seen[index] = i;
    if (!cam.contains("image") || !cam["image"].is_string()) {
      return KeyError(file, key + ".image", "must be a file name");
    }
    const std::string image = cam["image"].get<std::string>();
    if (CameraIndexFromFileName(image) != index) {
      return KeyError(file, key + ".image",
                      fmt::format("'{}' is not cam{}.jpg, .png or .pgm", image, index));
    }
    auto found = std::find_if(epoch->images.begin(), epoch->images.end(),
                              [&](const EpochImage& e) { return e.index == index; });
    if (found == epoch->images.end() || found->path.filename() != image) {
      return KeyError(file, key + ".image", fmt::format("'{}' is not in the epoch", image));
    }
    for (const char* dim : {"width", "height"}) {
      if (!cam.contains(dim)) continue;
      if (!cam[dim].is_number_integer() || cam[dim].get<int64_t>() <= 0 ||
          cam[dim].get<int64_t>() > 1 << 16) {
        return KeyError(file, key + "." + dim, "must be a positive integer");
      }
      (std::string_view(dim) == "width" ? found->width : found->height) = cam[dim].get<int>();
    }
    if (cam.contains("pixel_size_mm")) {
      if (!cam["pixel_size_mm"].is_number() || !(cam["pixel_size_mm"].get<double>() > 0.0)) {
        return KeyError(file, key + ".pixel_size_mm", "must be a number > 0");
      }
      found->pixel_size_mm = cam["pixel_size_mm"].get<double>();
    }
    if (cam.contains("timestamp_ns")) {
      if (!cam["timestamp_ns"].is_number_integer()) {
        return KeyError(file, key + ".timestamp_ns", "must be an integer");
      }
      found->timestamp_ns = cam["timestamp_ns"].get<int64_t>();
    }
  }
  epoch->has_metadata = true;
  return OkStatus();
}

const EpochImage* Epoch::FindCamera(int index) const {
  for (const EpochImage& image : images) {
    if (image.index == index) return &image;
  }
  return nullptr;
}

std::optional<int> CameraIndexFromFileName(std::string_view name) {
  if (name.substr(0, 3) != "cam") return std::nullopt;
  const size_t dot = name.rfind('.');
  if (dot == std::string_view::npos) return std::nullopt;
  const std::string_view ext = name.substr(dot + 1);
  if (ext != "jpg" && ext != "png" && ext != "pgm") return std::nullopt;
  const std::string_view digits = name.substr(3, dot - 3);
  if (digits.empty() || digits.size() > 5 || (digits.size() > 1 && digits.front() == '0')) {
    return std::nullopt;
  }
  int index = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
  if (ec != std::errc() || ptr != digits.data() + digits.size()) return std::nullopt;
  return index;
}

Expected<Epoch> ReadEpoch(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return MakeError(fmt::format("{}: not an epoch directory", dir.string()));
  }
  Epoch epoch;
  epoch.dir = dir;
  epoch.id = dir.filename().string();
  bool has_metadata = false;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name == kEpochMetadataFile) {
      has_metadata = true;
      continue;
    }
    const std::optional<int> index = CameraIndexFromFileName(name);
    if (!index || !it->is_regular_file(ec)) continue;
    if (const EpochImage* other = epoch.FindCamera(*index)) {
      return MakeError(fmt::format("{}: two images for camera {} ({} and {})", dir.string(), *index,
                                   other->path.filename().string(), name));
    }
    epoch.images.push_back({*index, it->path(), {}, {}, {}, {}});
  }
  if (ec) return MakeError(fmt::format("{}: cannot list: {}", dir.string(), ec.message()));
  std::sort(epoch.images.begin(), epoch.images.end(),
            [](const EpochImage& a, const EpochImage& b) { return a.index < b.index; });
  if (has_metadata) {
    const fs::path file = dir / kEpochMetadataFile;
    const Expected<std::string> text = ReadFile(file);
    if (!text.ok()) return text.failure();
    if (const Status s = ApplyEpochMetadata(file, *text, &epoch); !s.ok()) return s.failure();
  }
  return epoch;
}

Expected<Session> ReadSession(const fs::path& dir, std::vector<std::string>* skipped) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return MakeError(fmt::format("{}: not a session directory", dir.string()));
  }
  std::vector<fs::path> epoch_dirs;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().filename().string().front() == '.' || !it->is_directory(ec)) continue;
    epoch_dirs.push_back(it->path());
  }
  if (ec) return MakeError(fmt::format("{}: cannot list: {}", dir.string(), ec.message()));
  if (epoch_dirs.empty()) return MakeError(fmt::format("{}: no epoch directories", dir.string()));
  std::sort(epoch_dirs.begin(), epoch_dirs.end(), [](const fs::path& a, const fs::path& b) {
    return a.filename().string() < b.filename().string();
  });
  Session session;
  session.dir = dir;
  for (const fs::path& p : epoch_dirs) {
    Expected<Epoch> epoch = ReadEpoch(p);
    if (!epoch.ok()) {
      if (skipped == nullptr) return epoch.failure();
      skipped->push_back(epoch.error());
      continue;
    }
    session.epochs.push_back(std::move(epoch).value());
  }
  if (session.epochs.empty()) {
    return MakeError(fmt::format("{}: no readable epoch", dir.string()));
  }
  return session;
}

Expected<cv::Mat> LoadEpochImage(const EpochImage& image, const ImageLimits& limits) {
  const Expected<cv::Mat> read = ReadGreyImage(image.path, limits);
  if (!read.ok()) return read.failure();
  const cv::Mat& decoded = *read;
  if ((image.width && *image.width != decoded.cols) ||
      (image.height && *image.height != decoded.rows)) {
    return MakeError(fmt::format("{}: image is {}x{}, epoch.json says {}x{}", image.path.string(),
                                 decoded.cols, decoded.rows, image.width.value_or(decoded.cols),
                                 image.height.value_or(decoded.rows)));
  }
  return decoded;
}

std::string FormatEpochJson(const std::string& id, const std::vector<EpochImageData>& images) {
  json doc;
  doc["format"] = kEpochFormat;
  doc["id"] = id;
  doc["cameras"] = json::array();
  for (const EpochImageData& image : images) {
    json cam;
    cam["index"] = image.index;
    cam["image"] = fmt::format("cam{}.{}", image.index, image.extension);
    cam["width"] = image.width;
    cam["height"] = image.height;
    if (image.pixel_size_mm) cam["pixel_size_mm"] = *image.pixel_size_mm;
    if (image.timestamp_ns) cam["timestamp_ns"] = *image.timestamp_ns;
    doc["cameras"].push_back(cam);
  }
  return doc.dump(2) + "\n";
}

Status WriteEpoch(const fs::path& session_dir, const std::string& id,
                  const std::vector<EpochImageData>& images) {
  if (id.empty() || id.front() == '.' || id.find('/') != std::string::npos) {
    return MakeError(fmt::format("epoch id '{}' is not a directory name", id));
  }
  std::error_code ec;
  fs::create_directories(session_dir, ec);
  if (ec)
    return MakeError(fmt::format("{}: cannot create: {}", session_dir.string(), ec.message()));
  std::vector<NamedBytes> files;
  for (const EpochImageData& image : images) {
    if (image.extension != "jpg" && image.extension != "png" && image.extension != "pgm") {
      return MakeError(fmt::format("camera {}: image extension '{}' is not jpg, png or pgm",
                                   image.index, image.extension));
    }
    files.push_back({fmt::format("cam{}.{}", image.index, image.extension),
                     {reinterpret_cast<const std::byte*>(image.bytes.data()), image.bytes.size()}});
  }
  const std::string metadata = FormatEpochJson(id, images);
  files.push_back({std::string(kEpochMetadataFile),
                   {reinterpret_cast<const std::byte*>(metadata.data()), metadata.size()}});
  return WriteDirectoryAtomically(session_dir, id, files);
}

}  // namespace rigcal
