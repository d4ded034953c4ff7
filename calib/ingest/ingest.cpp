// SPDX-License-Identifier: Apache-2.0
#include "calib/ingest/ingest.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <set>

#include "calib/field/field.h"
#include "util/atomic_file.h"
#include "util/escape.h"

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
    if (!parsed) {
      return MakeError(EscapeControlBytes(at + ".code '" + code->get<std::string>() +
                                          "' is not four hex digits"));
    }
    if (col == m.end() || !col->is_number() || row == m.end() || !row->is_number()) {
      return MakeError(at + ": col and row must be numbers");
    }
    out.points.push_back({*parsed, Eigen::Vector2d(col->get<double>(), row->get<double>())});
  }
  // The labeller's reasons travel with the detections; read, never required.
  const auto rejected = d.find("rejected");
  if (rejected == d.end() || !rejected->is_array()) return out;
  for (const json& r : *rejected) {
    if (!r.is_object()) continue;
    const auto internal = r.find("internal");
    const auto why = r.find("why");
    if (internal == r.end() || !internal->is_number_integer() || why == r.end() ||
        !why->is_string()) {
      continue;
    }
    out.refused.emplace_back(internal->get<int>(), EscapeControlBytes(why->get<std::string>()));
  }
  if (out.points.empty() && !out.refused.empty()) {
    size_t found = rejected->size();
    if (const auto u = d.find("unlabelled"); u != d.end() && u->is_array()) found += u->size();
    out.note = NoneLabelledNote(found, out.refused.front().second);
  }
  return out;
}

std::string Pixel(const Eigen::Vector2d& p) { return fmt::format("({:g}, {:g})", p.x(), p.y()); }

// The points of one image that may be used: inside the image (pixel
// centres run from 0 to W - 1, docs/camera-model.md, so the image covers
// -0.5..W-0.5), of a field marker, each marker once. A marker measured
// twice at the same place is kept once; at two places neither is believed.
// `why` gets one line on what was left out, empty when nothing was.
std::vector<ImagePoint> CheckedPoints(const std::vector<ImagePoint>& points, const ImageGeometry& g,
                                      const std::function<bool(uint16_t)>& in_field,
                                      std::string* why) {
  std::vector<ImagePoint> kept;
  std::map<uint16_t, size_t> seen;  // code -> index in kept
  std::vector<uint16_t> ambiguous;
  int outside = 0, unknown = 0, repeated = 0;
  std::string first;
  auto note = [&](const std::string& what) {
    if (first.empty()) first = what;
  };
  for (const ImagePoint& p : points) {
    const Eigen::Vector2d& px = p.pixel;
    if (!std::isfinite(px.x()) || !std::isfinite(px.y()) || px.x() < -0.5 || px.y() < -0.5 ||
        px.x() > g.width - 0.5 || px.y() > g.height - 0.5) {
      ++outside;
      note(fmt::format("marker {} at {} is outside the {}x{} image", FormatExternalCode(p.code),
                       Pixel(px), g.width, g.height));
      continue;
    }
    if (!in_field(p.code)) {
      ++unknown;
      note(fmt::format("marker {} is not in the field", FormatExternalCode(p.code)));
      continue;
    }
    if (const auto it = seen.find(p.code); it != seen.end()) {
      ++repeated;
      if (kept[it->second].pixel != px) {
        ambiguous.push_back(p.code);
        note(fmt::format("marker {} is detected twice, at {} and {}", FormatExternalCode(p.code),
                         Pixel(kept[it->second].pixel), Pixel(px)));
      } else {
        note(fmt::format("marker {} is listed twice at {}", FormatExternalCode(p.code), Pixel(px)));
      }
      continue;
    }
    seen[p.code] = kept.size();
    kept.push_back(p);
  }
  int dropped_ambiguous = 0;
  if (!ambiguous.empty()) {
    std::vector<ImagePoint> unambiguous;
    for (const ImagePoint& p : kept) {
      if (std::find(ambiguous.begin(), ambiguous.end(), p.code) == ambiguous.end()) {
        unambiguous.push_back(p);
      } else {
        ++dropped_ambiguous;
      }
    }
    kept = std::move(unambiguous);
  }
  why->clear();
  const int left_out = outside + unknown + repeated + dropped_ambiguous;
  if (left_out > 0) {
    *why = fmt::format(
        "{} of {} detections left out ({} outside the image, {} not in the field, "
        "{} repeated); the first: {}",
        left_out, points.size(), outside, unknown, repeated + dropped_ambiguous, first);
  }
  return kept;
}

// Bit-for-bit the same detections: the same image counted twice.
bool SamePoints(const std::vector<ImagePoint>& a, const std::vector<ImagePoint>& b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](const ImagePoint& p, const ImagePoint& q) {
           return p.code == q.code && p.pixel == q.pixel;
         });
}

// Every image of the two epochs has the same detections (an image that sees
// no marker matches one that sees none), and at least one image has some.
bool SameEpoch(const ObservedEpoch& a, const ObservedEpoch& b) {
  if (a.shots.size() != b.shots.size()) return false;
  bool any_points = false;
  for (size_t i = 0; i < a.shots.size(); ++i) {
    if (a.shots[i].camera != b.shots[i].camera ||
        !SamePoints(a.shots[i].points, b.shots[i].points)) {
      return false;
    }
    any_points = any_points || !a.shots[i].points.empty();
  }
  return any_points;
}

}  // namespace

std::string NoneLabelledNote(size_t found, const std::string& why) {
  // A stored reason comes from a file: at most a line's worth of it.
  constexpr size_t kLongest = 160;
  const std::string reason = why.size() <= kLongest ? why : why.substr(0, kLongest) + "...";
  return fmt::format("{} marker{} found, none labelled ({}); image not used", found,
                     found == 1 ? "" : "s", reason);
}

Expected<SourcedPoints> StoredDetections::Points(const Epoch& epoch, const EpochImage& image) {
  const std::string name = ImageName(epoch, image);
  if (!epoch.has_metadata)
    return MakeError(name + ": no stored detections (the epoch has no epoch.json)");
  const std::filesystem::path path = epoch.dir / std::string(kEpochMetadataFile);
  const auto text = ReadFile(path);
  if (!text.ok()) return text.failure();
  const json root = json::parse(*text, nullptr, false);
  if (root.is_discarded() || !root.is_object())
    return MakeError(path.string() + ": not a JSON object");
  const auto d = FindDetections(root, image);
  if (!d.ok()) return d.failure();
  if (!*d) return MakeError(name + ": no stored detections in " + path.string());
  return ParseDetections(**d, path.string() + " (cam" + std::to_string(image.index) + ")");
}

Expected<SourcedPoints> DecodingSource::Points(const Epoch& epoch, const EpochImage& image) {
  const auto gray = LoadEpochImage(image, limits_);
  if (!gray.ok()) return gray.failure();
  auto decoded = decode_(*gray, ImageName(epoch, image));
  if (!decoded.ok()) return MakeError(ImageName(epoch, image) + ": " + decoded.error());
  SourcedPoints out = std::move(*decoded);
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
  return DecodingSource(decode_, limits_).Points(epoch, image);
}

Expected<SourcedPoints> ChessboardSource::Points(const Epoch& epoch, const EpochImage& image) {
  const auto gray = LoadEpochImage(image, limits_);
  if (!gray.ok()) return gray.failure();
  auto corners = DetectChessboard(*gray, board_);
  if (!corners.ok()) return MakeError(ImageName(epoch, image) + ": " + corners.error());
  SourcedPoints out;
  out.points = std::move(*corners);
  out.width = gray->cols;
  out.height = gray->rows;
  return out;
}

void TakeCodesFrom(const Field& field, IngestOptions* options) {
  options->field_codes.emplace();
  for (const FieldMarker& m : field.markers) {
    options->field_codes->insert(m.code);
    if (m.kind == MarkerKind::kCoded && m.internal >= 0) {
      options->coded_by_internal.emplace(m.internal, m.code);
    }
  }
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
  // Per coded marker the labeller refused somewhere: in how many images, the
  // first with its reason; and per code, the images it was labelled in.
  struct Refusals {
    int images = 0;
    std::string first;
  };
  std::map<uint16_t, Refusals> refusals;
  std::unordered_map<uint16_t, int> labelled_in;
  auto warn = [&](const std::string& line) {
    if (warnings) warnings->push_back(line);
  };
  auto in_field = [&](uint16_t code) {
    return options.field_codes ? options.field_codes->count(code) > 0
                               : data.FindControl(code) != nullptr;
  };
  std::vector<std::filesystem::path> read_sessions;  // as given, for messages
  std::vector<std::filesystem::path> canonical;      // the directories they are
  size_t first_epoch_of_batch = 0;
  for (size_t given = 0; given < options.sessions.size(); ++given) {
    const std::filesystem::path& session_path = options.sessions[given];
    std::error_code ec;
    const std::filesystem::path real = std::filesystem::weakly_canonical(session_path, ec);
    if (!ec) {
      const auto same = std::find(canonical.begin(), canonical.end(), real);
      if (same != canonical.end()) {
        warn(fmt::format("session {} is {} again; read once", session_path.string(),
                         read_sessions[static_cast<size_t>(same - canonical.begin())].string()));
        continue;
      }
    }
    const size_t b = data.batch_names.size();
    read_sessions.push_back(session_path);
    canonical.push_back(ec ? session_path : real);
    // A damaged epoch is skipped with a warning; the rest still calibrate.
    std::vector<std::string> skipped;
    const auto session = ReadSession(session_path, &skipped);
    if (!session.ok()) return session.failure();
    for (const std::string& why : skipped) warn("epoch skipped: " + why);
    std::string name = session_path.filename().string();
    if (name.empty()) name = session_path.parent_path().filename().string();
    data.batch_names.push_back(name);
    first_epoch_of_batch = data.epochs.size();
    // Epochs that repeat an earlier session's, and whose: said one by one,
    // or as one line when the whole session is a copy.
    std::vector<std::string> repeats;
    std::set<std::string> repeated_sessions;
    for (const Epoch& epoch : session->epochs) {
      ObservedEpoch observed;
      observed.id = epoch.id;
      observed.batch = static_cast<int>(b);
      // The epoch's images at once: decoding is most of the time, and the
      // sources are safe to call from several threads.
      std::vector<SourcedPoints> sourced(epoch.images.size());
      std::vector<std::string> failed(epoch.images.size());
      const auto read = [&](const cv::Range& range) {
        for (int k = range.start; k < range.end; ++k) {
          const auto i = static_cast<size_t>(k);
          auto got = source.Points(epoch, epoch.images[i]);
          if (got.ok())
            sourced[i] = std::move(*got);
          else
            failed[i] = got.error();
        }
      };
      const cv::Range all(0, static_cast<int>(epoch.images.size()));
      if (options.num_threads == 1)
        read(all);
      else
        cv::parallel_for_(all, read);
      for (size_t i = 0; i < epoch.images.size(); ++i) {
        const EpochImage& image = epoch.images[i];
        const std::string where = name + "/" + epoch.id + "/cam" + std::to_string(image.index);
        if (!failed[i].empty()) return MakeError(where + ": " + failed[i]);
        const SourcedPoints* points = &sourced[i];
        ImageGeometry g;
        g.width = image.width.value_or(points->width.value_or(0));
        g.height = image.height.value_or(points->height.value_or(0));
        if (g.width <= 0 || g.height <= 0) {
          // Neither epoch.json nor the source knows the size: read the image.
          const auto gray = LoadEpochImage(image, options.image_limits);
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
        } else if (it->second.width != g.width || it->second.height != g.height) {
          return MakeError(where + ": image size " + std::to_string(g.width) + "x" +
                           std::to_string(g.height) + " differs from " +
                           std::to_string(it->second.width) + "x" +
                           std::to_string(it->second.height) + " of " + geometry_from[image.index]);
        } else if (std::abs(it->second.pixel_size_mm - g.pixel_size_mm) > 1e-12) {
          return MakeError(where + ": pixel size " + fmt::format("{}", g.pixel_size_mm) +
                           " mm differs from " + fmt::format("{}", it->second.pixel_size_mm) +
                           " mm of " + geometry_from[image.index]);
        }
        Shot shot;
        shot.camera = image.index;
        shot.image = where;
        std::string why;
        for (const ImagePoint& p : CheckedPoints(points->points, g, in_field, &why)) {
          if (data.FindControl(p.code)) shot.points.push_back(p);
        }
        if (!why.empty()) warn(where + ": " + why);
        if (!points->note.empty()) warn(where + ": " + points->note);
        for (const auto& [internal, reason] : points->refused) {
          if (reason.rfind(kOffItsFieldPoint, 0) != 0) continue;  // a misread, not the field
          const auto coded = options.coded_by_internal.find(internal);
          if (coded == options.coded_by_internal.end()) continue;
          Refusals& r = refusals[coded->second];
          if (r.images++ == 0) r.first = where + ": " + reason;
        }
        for (const ImagePoint& p : shot.points) ++labelled_in[p.code];
        observed.shots.push_back(std::move(shot));
      }
      const auto copy = std::find_if(
          data.epochs.begin(), data.epochs.begin() + static_cast<long>(first_epoch_of_batch),
          [&](const ObservedEpoch& earlier) { return SameEpoch(earlier, observed); });
      if (copy != data.epochs.begin() + static_cast<long>(first_epoch_of_batch)) {
        const std::string& other = data.batch_names[static_cast<size_t>(copy->batch)];
        repeats.push_back(
            fmt::format("{}/{}: repeats the detections of {}/{} image for image; "
                        "left out",
                        name, epoch.id, other, copy->id));
        repeated_sessions.insert(other);
        continue;
      }
      data.epochs.push_back(std::move(observed));
    }
    if (!repeats.empty() && data.epochs.size() == first_epoch_of_batch) {
      // A copied session folder: no batch of its own (the batch analysis
      // would find it empty and blame a camera).
      std::string others;
      for (const std::string& o : repeated_sessions) others += (others.empty() ? "" : ", ") + o;
      warn(
          fmt::format("session {}: each of its {} epochs repeats the detections of {} (a copied "
                      "session folder?); left out",
                      session_path.string(), repeats.size(), others));
      data.batch_names.pop_back();
    } else {
      for (const std::string& line : repeats) warn(line);
    }
  }
  for (const auto& [code, r] : refusals) {
    const auto found = labelled_in.find(code);
    const int labelled = found == labelled_in.end() ? 0 : found->second;
    if (r.images < 2 || r.images <= labelled) continue;
    warn(fmt::format(
        "coded marker {} was refused in {} of the {} images that show it (first {}): are its "
        "field file row and its place on the wall the same?",
        FormatExternalCode(code), r.images, r.images + labelled, r.first));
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
