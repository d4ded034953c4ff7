#include "calib/ingest/ingest.h"

#include <map>
#include <nlohmann/json.hpp>

#include "util/atomic_file.h"

namespace rigcal {
namespace {

using nlohmann::json;

std::string ImageName(const Epoch& epoch, const EpochImage& image) {
  return (epoch.dir.filename() / image.path.filename()).string();
}

// The per-image detections object for `image` in epoch.json, or nullptr.
Expected<const json*> FindDetections(const json& root, const EpochImage& image) {
  if (const auto cams = root.find("cameras"); cams != root.end() && cams->is_array()) {
    for (const json& cam : *cams) {
      const auto index = cam.find("index");
      if (index == cam.end() || !index->is_number_integer() || index->get<int>() != image.index)
        continue;
      if (const auto d = cam.find("detections"); d != cam.end()) return &*d;
    }
  }
  if (const auto d = root.find("detections"); d != root.end() && d->is_object()) {
    const auto images = d->find("images");
    if (images != d->end() && images->is_array()) {
      const std::string file = image.path.filename().string();
      for (const json& im : *images) {
        const auto name = im.find("image");
        if (name == im.end() || !name->is_string()) continue;
        const std::string n = name->get<std::string>();
        if (n == file ||
            (n.size() > file.size() && n.compare(n.size() - file.size(), file.size(), file) == 0 &&
             n[n.size() - file.size() - 1] == '/')) {
          return &im;
        }
      }
    }
  }
  return static_cast<const json*>(nullptr);
}

Expected<SourcedPoints> ParseDetections(const json& d, const std::string& where) {
  SourcedPoints out;
  if (!d.is_object()) return MakeError(where + ": detections is not an object");
  if (const auto w = d.find("width"); w != d.end() && w->is_number_integer())
    out.width = w->get<int>();
  if (const auto h = d.find("height"); h != d.end() && h->is_number_integer())
    out.height = h->get<int>();
  const auto markers = d.find("markers");
  if (markers == d.end()) return out;
  if (!markers->is_array()) return MakeError(where + ": detections.markers is not an array");
  for (size_t i = 0; i < markers->size(); ++i) {
    const json& m = (*markers)[i];
    const std::string at = where + ": detections.markers[" + std::to_string(i) + "]";
    const auto code = m.find("code");
    const auto col = m.find("col");
    const auto row = m.find("row");
    if (code == m.end() || !code->is_string())
      return MakeError(at + ".code is missing or not a string");
    const auto parsed = ParseExternalCode(code->get<std::string>());
    if (!parsed)
      return MakeError(at + ".code '" + code->get<std::string>() + "' is not four hex digits");
    if (col == m.end() || !col->is_number() || row == m.end() || !row->is_number()) {
      return MakeError(at + ": col and row must be numbers");
    }
    out.points.push_back({*parsed, Eigen::Vector2d(col->get<double>(), row->get<double>())});
  }
  return out;
}

}  // namespace

Expected<SourcedPoints> StoredDetections::Points(const Epoch& epoch, const EpochImage& image) {
  const std::string name = ImageName(epoch, image);
  if (!epoch.has_metadata)
    return MakeError(name + ": no stored detections (the epoch has no epoch.json)");
  const std::filesystem::path path = epoch.dir / std::string(kEpochMetadataFile);
  const auto text = ReadFile(path);
  if (!text.ok()) return MakeError(text.error());
  const json root = json::parse(*text, nullptr, false);
  if (root.is_discarded() || !root.is_object())
    return MakeError(path.string() + ": not a JSON object");
  const auto d = FindDetections(root, image);
  if (!d.ok()) return MakeError(d.error());
  if (!*d) return MakeError(name + ": no stored detections in " + path.string());
  return ParseDetections(**d, path.string() + " (cam" + std::to_string(image.index) + ")");
}

Expected<SourcedPoints> DecodingSource::Points(const Epoch& epoch, const EpochImage& image) {
  const auto gray = LoadEpochImage(image);
  if (!gray.ok()) return MakeError(gray.error());
  auto points = decode_(*gray, ImageName(epoch, image));
  if (!points.ok()) return MakeError(ImageName(epoch, image) + ": " + points.error());
  SourcedPoints out;
  out.points = std::move(*points);
  out.width = gray->cols;
  out.height = gray->rows;
  return out;
}

Expected<SourcedPoints> StoredOrDecoded::Points(const Epoch& epoch, const EpochImage& image) {
  auto stored = stored_.Points(epoch, image);
  if (stored.ok() || !decode_) return stored;
  if (epoch.has_metadata) {
    // A malformed stored detection is an error, not a reason to decode.
    const auto text = ReadFile(epoch.dir / std::string(kEpochMetadataFile));
    if (text.ok()) {
      const json root = json::parse(*text, nullptr, false);
      const auto d =
          root.is_object() ? FindDetections(root, image) : Expected<const json*>(nullptr);
      if (d.ok() && *d) return stored;
    }
  }
  return DecodingSource(decode_).Points(epoch, image);
}

Expected<SourcedPoints> ChessboardSource::Points(const Epoch& epoch, const EpochImage& image) {
  const auto gray = LoadEpochImage(image);
  if (!gray.ok()) return MakeError(gray.error());
  auto corners = DetectChessboard(*gray, board_);
  if (!corners.ok()) return MakeError(ImageName(epoch, image) + ": " + corners.error());
  SourcedPoints out;
  out.points = std::move(*corners);
  out.width = gray->cols;
  out.height = gray->rows;
  return out;
}

Expected<CalibrationData> IngestSessions(const IngestOptions& options, ImagePointSource& source,
                                         std::unordered_map<uint16_t, ControlPoint> control,
                                         std::vector<std::string>* warnings) {
  if (options.sessions.empty()) return MakeError("no --epochs session given");
  if (options.pixel_size_mm && !(*options.pixel_size_mm > 0.0)) {
    return MakeError("--pixel-size-mm must be positive");
  }
  CalibrationData data;
  data.control = std::move(control);
  std::map<int, ImageGeometry> geometry;
  std::map<int, std::string> geometry_from;
  bool warned_pitch = false;
  for (size_t b = 0; b < options.sessions.size(); ++b) {
    // A damaged epoch is skipped with a warning; the rest still calibrate.
    std::vector<std::string> skipped;
    const auto session = ReadSession(options.sessions[b], &skipped);
    if (!session.ok()) return MakeError(session.error());
    if (warnings) {
      for (const std::string& why : skipped) warnings->push_back("epoch skipped: " + why);
    }
    std::string name = options.sessions[b].filename().string();
    if (name.empty()) name = options.sessions[b].parent_path().filename().string();
    data.batch_names.push_back(name);
    for (const Epoch& epoch : session->epochs) {
      ObservedEpoch observed;
      observed.id = epoch.id;
      observed.batch = static_cast<int>(b);
      for (const EpochImage& image : epoch.images) {
        const std::string where = name + "/" + epoch.id + "/cam" + std::to_string(image.index);
        auto points = source.Points(epoch, image);
        if (!points.ok()) return MakeError(where + ": " + points.error());
        ImageGeometry g;
        g.width = image.width.value_or(points->width.value_or(0));
        g.height = image.height.value_or(points->height.value_or(0));
        if (g.width <= 0 || g.height <= 0) {
          // Neither epoch.json nor the source knows the size: read the image.
          const auto gray = LoadEpochImage(image);
          if (!gray.ok()) return MakeError(where + ": " + gray.error());
          g.width = gray->cols;
          g.height = gray->rows;
        }
        if (image.pixel_size_mm) {
          g.pixel_size_mm = *image.pixel_size_mm;
        } else if (options.pixel_size_mm) {
          g.pixel_size_mm = *options.pixel_size_mm;
        } else {
          g.pixel_size_mm = 1.0;
          if (!warned_pitch && warnings) {
            warnings->push_back(where +
                                ": pixel size unknown (no epoch.json value, no --pixel-size-mm); "
                                "working in pixels");
          }
          warned_pitch = true;
        }
        const auto [it, inserted] = geometry.emplace(image.index, g);
        if (inserted) {
          geometry_from[image.index] = where;
        } else if (it->second.width != g.width || it->second.height != g.height ||
                   std::abs(it->second.pixel_size_mm - g.pixel_size_mm) > 1e-12) {
          return MakeError(where + ": image geometry " + std::to_string(g.width) + "x" +
                           std::to_string(g.height) + " differs from " +
                           geometry_from[image.index]);
        }
        Shot shot;
        shot.camera = image.index;
        shot.image = where;
        for (const ImagePoint& p : points->points) {
          if (data.FindControl(p.code)) shot.points.push_back(p);
        }
        observed.shots.push_back(std::move(shot));
      }
      data.epochs.push_back(std::move(observed));
    }
  }
  if (geometry.empty()) return MakeError("the sessions hold no image");
  const int m = geometry.rbegin()->first + 1;
  data.cameras.resize(static_cast<size_t>(m));
  for (int i = 0; i < m; ++i) {
    const auto it = geometry.find(i);
    if (it == geometry.end()) {
      return MakeError("camera " + std::to_string(i) + " has no image in any epoch (cameras 0-" +
                       std::to_string(m - 1) + " are expected)");
    }
    data.cameras[static_cast<size_t>(i)] = it->second;
  }
  return data;
}

}  // namespace rigcal
