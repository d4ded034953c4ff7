// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/detections.h"

#include <cmath>
#include <nlohmann/json.hpp>

namespace rigcal {
namespace {

using nlohmann::json;

double RoundCoordinate(double v) { return std::round(v * 1e4) / 1e4; }

json MarkerToJson(const MarkerDetection& m, bool with_code, bool with_why) {
  json j = json::object();
  if (with_code && m.code) j["code"] = FormatExternalCode(*m.code);
  j["kind"] = std::string(MarkerKindName(m.kind));
  if (m.kind == MarkerKind::kCoded) j["internal"] = m.internal;
  j["col"] = RoundCoordinate(m.pixel.x());
  j["row"] = RoundCoordinate(m.pixel.y());
  if (with_why) j["why"] = m.why;
  return j;
}

// Reads one marker object; returns an error naming `where`.
Expected<MarkerDetection> MarkerFromJson(const json& j, const std::string& where, bool need_code,
                                         bool need_why) {
  if (!j.is_object()) return MakeError(where + ": not an object");
  MarkerDetection m;
  const auto kind = j.find("kind");
  if (kind == j.end() || !kind->is_string()) return MakeError(where + ".kind: missing");
  if (*kind == "common") {
    m.kind = MarkerKind::kCommon;
  } else if (*kind == "coded") {
    m.kind = MarkerKind::kCoded;
  } else {
    return MakeError(where + ".kind: '" + kind->get<std::string>() +
                     "' is neither 'common' nor 'coded'");
  }
  for (const char* key : {"col", "row"}) {
    const auto v = j.find(key);
    if (v == j.end() || !v->is_number()) {
      return MakeError(where + "." + key + ": missing or not a number");
    }
  }
  m.pixel = {j["col"].get<double>(), j["row"].get<double>()};
  if (!std::isfinite(m.pixel.x()) || !std::isfinite(m.pixel.y())) {
    return MakeError(where + ": col/row not finite");
  }
  if (m.kind == MarkerKind::kCoded) {
    const auto internal = j.find("internal");
    if (internal == j.end() || !internal->is_number_integer() || *internal < 0 || *internal > 63) {
      return MakeError(where + ".internal: missing or not in 0-63");
    }
    m.internal = internal->get<int>();
  }
  const auto code = j.find("code");
  if (code != j.end()) {
    if (!code->is_string()) return MakeError(where + ".code: not a string");
    const auto parsed = ParseExternalCode(code->get<std::string>());
    if (!parsed) {
      return MakeError(where + ".code: '" + code->get<std::string>() + "' is not four hex digits");
    }
    m.code = *parsed;
  } else if (need_code) {
    return MakeError(where + ".code: missing");
  }
  const auto why = j.find("why");
  if (why != j.end() && why->is_string()) {
    m.why = why->get<std::string>();
  } else if (need_why) {
    return MakeError(where + ".why: missing");
  }
  return m;
}

}  // namespace

std::string FormatDetections(const Detections& detections) {
  json images = json::array();
  for (const ImageDetections& image : detections.images) {
    json markers = json::array(), unlabelled = json::array(), rejected = json::array();
    for (const auto& m : image.markers) markers.push_back(MarkerToJson(m, true, false));
    for (const auto& m : image.unlabelled) unlabelled.push_back(MarkerToJson(m, false, false));
    for (const auto& m : image.rejected) rejected.push_back(MarkerToJson(m, false, true));
    json out = {{"image", image.image},
                {"width", image.width},
                {"height", image.height},
                {"markers", std::move(markers)},
                {"unlabelled", std::move(unlabelled)},
                {"rejected", std::move(rejected)}};
    if (!image.too_small.empty()) {
      json too_small = json::array();
      for (const TooSmallMarker& m : image.too_small) {
        too_small.push_back({{"kind", std::string(MarkerKindName(m.kind))},
                             {"col", RoundCoordinate(m.pixel.x())},
                             {"row", RoundCoordinate(m.pixel.y())},
                             {"size_px", std::round(m.size_px * 10.0) / 10.0}});
      }
      out["too_small"] = std::move(too_small);
    }
    images.push_back(std::move(out));
  }
  const json doc = {{"format", std::string(kDetectionsFormat)}, {"images", std::move(images)}};
  return doc.dump(1) + "\n";
}

Expected<Detections> ParseDetections(std::string_view text, const std::string& source) {
  const json doc = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return MakeError(source + ": not valid JSON");
  if (!doc.is_object()) return MakeError(source + ": top level is not an object");
  const auto format = doc.find("format");
  if (format == doc.end() || !format->is_string() || *format != kDetectionsFormat) {
    return MakeError(source + ": format: expected '" + std::string(kDetectionsFormat) + "'");
  }
  const auto images = doc.find("images");
  if (images == doc.end() || !images->is_array()) {
    return MakeError(source + ": images: missing or not an array");
  }
  Detections out;
  for (size_t i = 0; i < images->size(); ++i) {
    const json& ji = (*images)[i];
    const std::string where = source + ": images[" + std::to_string(i) + "]";
    if (!ji.is_object()) return MakeError(where + ": not an object");
    ImageDetections image;
    if (const auto name = ji.find("image"); name != ji.end() && name->is_string()) {
      image.image = name->get<std::string>();
    } else {
      return MakeError(where + ".image: missing");
    }
    for (const char* key : {"width", "height"}) {
      const auto v = ji.find(key);
      if (v == ji.end() || !v->is_number_integer() || *v < 0) {
        return MakeError(where + "." + key + ": missing or not a non-negative integer");
      }
    }
    image.width = ji["width"].get<int>();
    image.height = ji["height"].get<int>();
    struct List {
      const char* key;
      std::vector<MarkerDetection>* into;
      bool need_code, need_why;
    };
    for (const List& list : {List{"markers", &image.markers, true, false},
                             List{"unlabelled", &image.unlabelled, false, false},
                             List{"rejected", &image.rejected, false, true}}) {
      const auto arr = ji.find(list.key);
      if (arr == ji.end()) continue;  // an empty list may be left out
      if (!arr->is_array()) return MakeError(where + "." + list.key + ": not an array");
      for (size_t k = 0; k < arr->size(); ++k) {
        auto m = MarkerFromJson((*arr)[k], where + "." + list.key + "[" + std::to_string(k) + "]",
                                list.need_code, list.need_why);
        if (!m.ok()) return m.failure();
        list.into->push_back(std::move(*m));
      }
    }
    if (const auto arr = ji.find("too_small"); arr != ji.end()) {
      if (!arr->is_array()) return MakeError(where + ".too_small: not an array");
      for (size_t k = 0; k < arr->size(); ++k) {
        const json& jt = (*arr)[k];
        const std::string at = where + ".too_small[" + std::to_string(k) + "]";
        // Kind and position read as a marker's; too-small coded markers have no internal code.
        json as_marker = jt;
        if (as_marker.is_object()) as_marker["internal"] = 0;
        auto m = MarkerFromJson(as_marker, at, false, false);
        if (!m.ok()) return m.failure();
        const auto size = jt.find("size_px");
        if (size == jt.end() || !size->is_number() || !(size->get<double>() >= 0.0))
          return MakeError(at + ".size_px: missing or not a non-negative number");
        image.too_small.push_back({m->kind, m->pixel, size->get<double>()});
      }
    }
    out.images.push_back(std::move(image));
  }
  return out;
}

}  // namespace rigcal
