// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/dataset.h"

#include <fmt/format.h>

#include <atomic>
#include <nlohmann/json.hpp>
#include <thread>

#include "calib/epoch/epoch.h"
#include "calib/model/lens_models.h"
#include "calib/model/rotation.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json Vector(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json Matrix(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

json Interior(const CameraInterior& interior) {
  json j;
  const auto names = InteriorParamNames(interior.model);
  for (int i = 0; i < interior.size(); ++i)
    j[std::string(names[static_cast<size_t>(i)])] = interior[i];
  return j;
}

// An exterior orientation world_from_cam: R of docs/camera-model.md and Xs.
json Exterior(const Rigid3d& world_from_cam) {
  return {{"R", Matrix(world_from_cam.rotation)},
          {"Xs_mm", Vector(world_from_cam.translation)},
          {"phi_omega_kappa_deg", Vector(PhiOmegaKappaDegFromRotation(world_from_cam.rotation))}};
}

}  // namespace

Status DatasetOptions::Validate() const {
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return MakeError("dataset options: jpeg_quality must be in 1..100");
  }
  if (threads < 1) return MakeError("dataset options: threads must be >= 1");
  return render.Validate();
}

json TruthCameras(const SimRig& rig) {
  json cameras = json::array();
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const SimCamera& cam = rig.cameras[c];
    cameras.push_back({{"index", c},
                       {"width", cam.geometry.width},
                       {"height", cam.geometry.height},
                       {"pixel_size_mm", cam.geometry.pixel_size_mm},
                       {"model", std::string(LensModelName(cam.interior.model))},
                       {"interior", Interior(cam.interior)},
                       // master_from_cam = master_from_cam: R_i, T_i of docs/camera-model.md.
                       {"relative",
                        {{"R", Matrix(cam.master_from_cam.rotation)},
                         {"T_mm", Vector(cam.master_from_cam.translation)},
                         {"phi_omega_kappa_deg",
                          Vector(PhiOmegaKappaDegFromRotation(cam.master_from_cam.rotation))}}},
                       {"mount",
                        {{"position_mm", Vector(cam.nominal.position_mm)},
                         {"heading_deg", cam.nominal.heading_deg},
                         {"tilt_deg", cam.nominal.tilt_deg},
                         {"roll_deg", cam.nominal.roll_deg}}}});
  }
  return cameras;
}

json TruthExterior(const Rigid3d& world_from_cam) { return Exterior(world_from_cam); }

std::string FormatTruthJson(const SyntheticScene& scene, const DatasetOptions& options) {
  json doc;
  doc["format"] = kTruthFormat;
  doc["seed"] = scene.options.seed;
  doc["master"] = scene.rig.master;
  doc["image_format"] = ImageFormatExtension(options.format);
  doc["cameras"] = TruthCameras(scene.rig);
  const FieldOptions& fo = scene.field.options;
  json planes = json::array();
  for (const FieldPlane& p : scene.field.planes) {
    planes.push_back({{"name", p.name},
                      {"origin_mm", Vector(p.origin)},
                      {"u", Vector(p.u)},
                      {"v", Vector(p.v)},
                      {"n", Vector(p.n)},
                      {"first_column", p.first_column},
                      {"columns", p.num_columns},
                      {"first_row", p.first_row},
                      {"rows", p.num_rows}});
  }
  doc["field"] = {{"file", "field.csv"},
                  {"truth_file", "field_truth.csv"},
                  {"pitch_mm", fo.pitch_mm},
                  {"coded_radius_mm", fo.coded_radius_mm},
                  {"common_side_mm", fo.common_side_mm},
                  {"sheet_side_mm", fo.sheet_side_mm},
                  {"survey_sigma_mm", fo.survey_sigma_mm},
                  {"markers", scene.field.truth.markers.size()},
                  {"planes", planes}};
  if (const auto& placement = scene.field.placement) {
    // field.csv is the nominal field; field_truth.csv where the markers hang.
    doc["field"]["unsurveyed"] = {{"placement", placement->method},
                                  {"sigma_in_mm", placement->sigma_in_mm},
                                  {"sigma_across_mm", placement->sigma_across_mm},
                                  {"sigma_turn_deg", placement->sigma_turn_deg}};
    if (placement->method == "sheets") {
      doc["field"]["unsurveyed"]["sheet_columns"] = placement->sheet_columns;
      doc["field"]["unsurveyed"]["sheet_rows"] = placement->sheet_rows;
    }
    doc["field"].erase("survey_sigma_mm");
  }
  doc["sessions"] = json::array();
  for (size_t b = 0; b < scene.batches.size(); ++b) {
    const SimBatch& batch = scene.batches[b];
    json epochs = json::array();
    for (size_t e = 0; e < batch.epochs.size(); ++e) {
      const SimEpoch& epoch = batch.epochs[e];
      json images = json::array();
      for (size_t c = 0; c < scene.rig.cameras.size(); ++c) {
        json markers = json::array();
        for (const TrueImagePoint& p : scene.observations[b][e][c]) {
          json m = {{"code", FormatExternalCode(p.code)},
                    {"kind", MarkerKindName(p.kind)},
                    {"col", p.pixel.x()},
                    {"row", p.pixel.y()}};
          if (p.kind == MarkerKind::kCoded) m["internal"] = p.internal;
          markers.push_back(m);
        }
        images.push_back({{"camera", c},
                          {"image", fmt::format("{}/{}/cam{}.{}", batch.name, epoch.id, c,
                                                ImageFormatExtension(options.format))},
                          {"world_from_cam", Exterior(scene.WorldFromCam(b, e, c))},
                          {"markers", markers}});
      }
      epochs.push_back({{"id", epoch.id},
                        {"station", epoch.station},
                        {"heading", epoch.heading},
                        {"world_from_master", Exterior(epoch.world_from_master)},
                        {"images", images}});
    }
    doc["sessions"].push_back({{"name", batch.name}, {"epochs", epochs}});
  }
  return doc.dump(1) + "\n";
}

uint64_t FrameSeed(uint64_t seed, size_t batch, size_t epoch, size_t camera) {
  return MixSeed(seed, 1000 + ((batch * 100000 + epoch) * 1000 + camera));
}

Status WriteRenderedEpoch(const fs::path& session, const std::string& id, size_t epoch_index,
                          const SimRig& rig, const DatasetOptions& options,
                          const std::function<Expected<cv::Mat>(size_t camera)>& render) {
  // The cameras of one epoch render in parallel; the epoch is then
  // published whole.
  const size_t m = rig.cameras.size();
  std::vector<EpochImageData> images(m);
  std::vector<std::string> errors(m);
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t c; (c = next++) < m;) {
      const SimCamera& cam = rig.cameras[c];
      auto image = render(c);
      if (!image.ok()) {
        errors[c] = image.error();
        continue;
      }
      auto bytes = EncodeImage(*image, options.format, options.jpeg_quality);
      if (!bytes.ok()) {
        errors[c] = bytes.error();
        continue;
      }
      EpochImageData& data = images[c];
      data.index = static_cast<int>(c);
      data.extension = ImageFormatExtension(options.format);
      data.bytes = std::move(bytes).value();
      data.width = cam.geometry.width;
      data.height = cam.geometry.height;
      data.pixel_size_mm = cam.geometry.pixel_size_mm;
      // Synthetic capture times: one epoch a second, 1 ms skew per camera.
      data.timestamp_ns =
          static_cast<int64_t>(epoch_index) * 1'000'000'000 + static_cast<int64_t>(c) * 1'000'000;
    }
  };
  std::vector<std::thread> workers;
  const size_t threads = std::min<size_t>(static_cast<size_t>(options.threads), m);
  for (size_t t = 1; t < threads; ++t) workers.emplace_back(work);
  work();
  for (std::thread& t : workers) t.join();
  for (size_t c = 0; c < m; ++c) {
    if (!errors[c].empty()) {
      return MakeError(
          fmt::format("{}/{} camera {}: {}", session.filename().string(), id, c, errors[c]));
    }
  }
  return WriteEpoch(session, id, images);
}

Status PrepareDatasetDirectory(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    return MakeError(
        fmt::format("{}: exists and is not empty; give a new directory", dir.string()));
  }
  fs::create_directories(dir, ec);
  if (ec) return MakeError(fmt::format("{}: cannot create: {}", dir.string(), ec.message()));
  return OkStatus();
}

Expected<DatasetSummary> WriteDataset(const SyntheticScene& scene, const fs::path& dir,
                                      const DatasetOptions& options) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  if (const Status s = PrepareDatasetDirectory(dir); !s.ok()) return s.failure();
  if (const Status s = WriteFieldFile(dir / "field.csv", scene.field.surveyed); !s.ok()) {
    return s.failure();
  }
  if (const Status s = WriteFieldFile(dir / "field_truth.csv", scene.field.truth); !s.ok()) {
    return s.failure();
  }

  DatasetSummary summary;
  summary.dir = dir;
  summary.sessions = scene.batches.size();
  summary.markers = scene.field.truth.markers.size();
  for (const FieldMarker& m : scene.field.truth.markers)
    summary.coded_markers += m.kind == MarkerKind::kCoded;
  const size_t m = scene.rig.cameras.size();
  summary.points_per_camera.assign(m, 0);
  summary.images_with_points.assign(m, 0);
  for (size_t b = 0; b < scene.batches.size(); ++b) {
    for (size_t e = 0; e < scene.batches[b].epochs.size(); ++e) {
      ++summary.epochs;
      for (size_t c = 0; c < m; ++c) {
        const size_t n = scene.observations[b][e][c].size();
        summary.points_per_camera[c] += n;
        summary.images_with_points[c] += n > 0;
        summary.image_points += n;
      }
    }
  }

  if (options.write_images) {
    for (size_t b = 0; b < scene.batches.size(); ++b) {
      const SimBatch& batch = scene.batches[b];
      for (size_t e = 0; e < batch.epochs.size(); ++e) {
        const Status s = WriteRenderedEpoch(
            dir / batch.name, batch.epochs[e].id, e, scene.rig, options, [&](size_t c) {
              return RenderImage(scene.field, scene.rig.cameras[c], scene.WorldFromCam(b, e, c),
                                 options.render, FrameSeed(scene.options.seed, b, e, c));
            });
        if (!s.ok()) return s.failure();
        summary.images += m;
        if (options.on_epoch) options.on_epoch(summary.images / m, summary.epochs);
      }
    }
  }
  if (const Status s = WriteFileAtomically(dir / "truth.json", FormatTruthJson(scene, options));
      !s.ok()) {
    return s.failure();
  }
  return summary;
}

}  // namespace rigcal
