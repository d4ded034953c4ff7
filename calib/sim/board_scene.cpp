// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/board_scene.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "calib/model/camera_model.h"
#include "calib/model/rig.h"
#include "calib/sim/random.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

using nlohmann::json;

constexpr double kDegToRad = std::numbers::pi / 180.0;
// As in the renderer: supersample where an edge comes within this many pixel
// footprints.
constexpr double kEdgeFootprints = 0.9;
// The white border around the squares, in squares.
constexpr double kBorderSquares = 1.0;

Eigen::Matrix3d AxisRotation(int axis, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

// The board's centre in the board frame.
Eigen::Vector3d BoardCentre(const BoardOptions& b) {
  return {0.5 * (b.columns - 1) * b.square_mm, 0.5 * (b.rows - 1) * b.square_mm, 0.0};
}

// Width and height of the board with its border (mm).
Eigen::Vector2d BoardExtent(const BoardOptions& b) {
  return {(b.columns + 1 + 2 * kBorderSquares) * b.square_mm,
          (b.rows + 1 + 2 * kBorderSquares) * b.square_mm};
}

// A board at `centre` facing along `view` (its Z), X along `right` (made
// orthogonal), then tilted about its own X and Y and rolled about Z.
Rigid3d BoardPose(const BoardOptions& b, const Eigen::Vector3d& centre, const Eigen::Vector3d& view,
                  const Eigen::Vector3d& right, double tilt_x, double tilt_y, double roll) {
  const Eigen::Vector3d z = view.normalized();
  const Eigen::Vector3d x = (right - right.dot(z) * z).normalized();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);  // down in an upright camera's view
  r.col(2) = z;
  r = r * AxisRotation(0, tilt_x) * AxisRotation(1, tilt_y) * AxisRotation(2, roll);
  Rigid3d pose;
  pose.rotation = r;
  pose.translation = centre - r * BoardCentre(b);
  return pose;
}

// Reflectance of the board at a pixel: the squares (top-left black), the
// white border, its plain back, or the background.
class BoardSampler {
 public:
  BoardSampler(const BoardOptions& board, const SimCamera& camera, const Rigid3d& world_from_cam,
               const Rigid3d& world_from_board, const RenderOptions& options)
      : board_(board), camera_(camera), options_(options) {
    board_from_world_ = world_from_board.Inverse().rotation;
    centre_ = world_from_board.Inverse() * world_from_cam.translation;
    cam_rotation_ = board_from_world_ * world_from_cam.rotation;
    footprint_per_mm_ =
        camera.geometry.pixel_size_mm / PinholeOf(camera.interior, camera.geometry).f;
  }

  double Sample(double col, double row, bool* edge) const {
    if (edge) *edge = false;
    Eigen::Vector3d cam_ray;
    if (!CameraRay(camera_, col, row, &cam_ray)) return options_.background;
    const Eigen::Vector3d d = cam_rotation_ * cam_ray;
    if (std::abs(d.z()) < 1e-12) return options_.background;
    const double t = -centre_.z() / d.z();
    if (t <= 0.0) return options_.background;
    const Eigen::Vector3d p = centre_ + t * d;
    const double sq = board_.square_mm;
    // In squares from the first inner corner.
    const double u = p.x() / sq, v = p.y() / sq;
    const double lo = -1.0 - kBorderSquares;
    const double hu = board_.columns + kBorderSquares, hv = board_.rows + kBorderSquares;
    double reach = 0.0;
    if (edge) {
      const double cos_incidence = std::max(std::abs(d.z()) / d.norm(), 0.05);
      reach = kEdgeFootprints * t * d.norm() * footprint_per_mm_ / cos_incidence / sq;
    }
    const double to_border = std::min({u - lo, hu - u, v - lo, hv - v});
    if (to_border < 0.0) {
      if (edge) *edge = -to_border < reach;
      return options_.background;
    }
    if (centre_.z() > 0.0) {  // the back of the board
      if (edge) *edge = to_border < reach;
      return options_.wall;
    }
    double nearest = to_border;
    double reflectance = options_.paper;
    if (u >= -1.0 && v >= -1.0 && u < board_.columns && v < board_.rows) {
      const int i = static_cast<int>(std::floor(u + 1.0)),
                j = static_cast<int>(std::floor(v + 1.0));
      if ((i + j) % 2 == 0) reflectance = options_.ink;
      nearest = std::min({nearest, std::abs(u - std::round(u)), std::abs(v - std::round(v))});
    } else {
      // Outside the squares, near them: the distance to the squares' outline.
      const double du = std::max({-1.0 - u, u - board_.columns, 0.0});
      const double dv = std::max({-1.0 - v, v - board_.rows, 0.0});
      nearest = std::min(nearest, std::hypot(du, dv));
    }
    if (edge) *edge = nearest < reach;
    return reflectance;
  }

 private:
  const BoardOptions& board_;
  const SimCamera& camera_;
  const RenderOptions& options_;
  Eigen::Matrix3d board_from_world_, cam_rotation_;
  Eigen::Vector3d centre_;  // the camera's centre in the board frame
  double footprint_per_mm_ = 0.0;
};

}  // namespace

Status BoardOptions::Validate() const {
  if (columns < 2 || rows < 2 || columns > 255 || rows > 255) {
    return MakeError("board: 2 to 255 inner corners per side");
  }
  if (!(square_mm > 0.0)) return MakeError("board: the square size must be > 0");
  return OkStatus();
}

Status BoardSceneOptions::Validate() const {
  if (const Status s = board.Validate(); !s.ok()) return s;
  if (const Status s = rig.Validate(); !s.ok()) return s;
  if (batches < 1) return MakeError("board scene: at least one batch");
  if (poses_per_camera < 0 || poses_per_pair < 0 || poses_per_camera + poses_per_pair < 1) {
    return MakeError("board scene: poses per camera and per pair must be >= 0, not both 0");
  }
  if (!(min_fill > 0.0 && min_fill <= max_fill && max_fill < 1.0)) {
    return MakeError("board scene: need 0 < min_fill <= max_fill < 1");
  }
  if (!(max_tilt_deg >= 0.0 && max_tilt_deg < 80.0) || !(max_roll_deg >= 0.0) ||
      !(margin_px >= 0.0) || !(max_incidence_deg > 0.0 && max_incidence_deg < 90.0)) {
    return MakeError("board scene: tilt in [0, 80), roll, margin >= 0, incidence in (0, 90)");
  }
  return OkStatus();
}

size_t BoardScene::NumImagePoints() const {
  size_t n = 0;
  for (const auto& batch : corners) {
    for (const EpochPoints& epoch : batch) {
      for (const CameraPoints& cam : epoch) n += cam.size();
    }
  }
  return n;
}

CameraPoints VisibleBoardCorners(const BoardSceneOptions& options, const SimCamera& camera,
                                 const Rigid3d& world_from_cam, const Rigid3d& world_from_board) {
  const BoardOptions& b = options.board;
  const ImageGeometry& g = camera.geometry;
  // From the front, not too obliquely.
  const Eigen::Vector3d to_camera = world_from_cam.translation - world_from_board * BoardCentre(b);
  const Eigen::Vector3d front = -world_from_board.rotation.col(2);
  if (front.dot(to_camera) < std::cos(options.max_incidence_deg * kDegToRad) * to_camera.norm()) {
    return {};
  }
  auto inside = [&](const Eigen::Vector3d& x_board, Eigen::Vector2d* pixel) {
    return ProjectToPixel(camera.interior, g, world_from_cam, world_from_board * x_board, pixel) &&
           pixel->x() >= options.margin_px && pixel->x() <= g.width - 1 - options.margin_px &&
           pixel->y() >= options.margin_px && pixel->y() <= g.height - 1 - options.margin_px;
  };
  // The white border's outline, sampled along its edges.
  const double sq = b.square_mm;
  const double x0 = (-1.0 - kBorderSquares) * sq, x1 = (b.columns + kBorderSquares) * sq;
  const double y0 = (-1.0 - kBorderSquares) * sq, y1 = (b.rows + kBorderSquares) * sq;
  Eigen::Vector2d pixel;
  constexpr int kSteps = 8;
  for (int k = 0; k <= kSteps; ++k) {
    const double a = static_cast<double>(k) / kSteps;
    for (const Eigen::Vector3d& x : {Eigen::Vector3d(x0 + a * (x1 - x0), y0, 0.0),
                                     Eigen::Vector3d(x0 + a * (x1 - x0), y1, 0.0),
                                     Eigen::Vector3d(x0, y0 + a * (y1 - y0), 0.0),
                                     Eigen::Vector3d(x1, y0 + a * (y1 - y0), 0.0)}) {
      if (!inside(x, &pixel)) return {};
    }
  }
  CameraPoints corners;
  for (int r = 0; r < b.rows; ++r) {
    for (int c = 0; c < b.columns; ++c) {
      if (!inside(Eigen::Vector3d(c * sq, r * sq, 0.0), &pixel)) return {};
      corners.push_back({MakeExternalCode(c, r), MarkerKind::kCommon, -1, -1, pixel});
    }
  }
  std::sort(corners.begin(), corners.end(),
            [](const TrueImagePoint& p, const TrueImagePoint& q) { return p.code < q.code; });
  return corners;
}

Expected<BoardScene> MakeBoardScene(const BoardSceneOptions& options) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  BoardScene scene;
  scene.options = options;
  auto rig = MakeRig(options.rig, options.seed);
  if (!rig.ok()) return rig.failure();
  scene.rig = std::move(rig).value();
  const size_t m = scene.rig.cameras.size();
  const BoardOptions& b = options.board;
  const Eigen::Vector2d extent = BoardExtent(b);
  Random random(MixSeed(options.seed, 7));
  auto tilt = [&](double scale) {
    return random.Uniform(-scale, scale) * options.max_tilt_deg * kDegToRad;
  };
  auto roll = [&] {
    return random.Uniform(-options.max_roll_deg, options.max_roll_deg) * kDegToRad;
  };
  auto sees = [&](size_t c, const Rigid3d& board) {
    return !VisibleBoardCorners(options, scene.rig.cameras[c], scene.WorldFromCam(c), board)
                .empty();
  };

  for (int batch = 0; batch < options.batches; ++batch) {
    std::vector<BoardEpoch> epochs;
    // In each camera's view, filling a varying part of the image.
    for (size_t c = 0; c < m; ++c) {
      const SimCamera& cam = scene.rig.cameras[c];
      const Rigid3d& world_from_cam = scene.WorldFromCam(c);
      const double width_mm = cam.geometry.width * cam.geometry.pixel_size_mm;
      const double height_mm = cam.geometry.height * cam.geometry.pixel_size_mm;
      const double f_mm = PinholeOf(cam.interior, cam.geometry).f;
      int made = 0;
      for (int attempt = 0;
           made < options.poses_per_camera && attempt < 60 * options.poses_per_camera; ++attempt) {
        const double fill = random.Uniform(options.min_fill, options.max_fill);
        const double distance = extent.x() * f_mm / (fill * width_mm);
        const double fill_v = extent.y() * f_mm / (distance * height_mm);
        const double su = 0.45 * std::max(0.0, 1.0 - fill), sv = 0.45 * std::max(0.0, 1.0 - fill_v);
        const Eigen::Vector3d ray_cam(random.Uniform(-su, su) * width_mm,
                                      random.Uniform(-sv, sv) * height_mm, -f_mm);
        const Eigen::Vector3d ray = world_from_cam.rotation * ray_cam.normalized();
        const Rigid3d pose = BoardPose(
            b, world_from_cam.translation + distance * ray, -world_from_cam.rotation.col(2),
            world_from_cam.rotation.col(0), tilt(1.0), tilt(1.0), roll());
        if (!sees(c, pose)) continue;
        epochs.push_back({"", pose, {static_cast<int>(c)}});
        ++made;
      }
      if (made == 0) {
        return MakeError(
            fmt::format("board scene: camera {} never sees the whole {}x{} board of {} mm squares",
                        c, b.columns, b.rows, b.square_mm));
      }
    }
    // In the overlap of every pair of cameras whose views overlap: the
    // nearest distance at which both see the whole board.
    for (size_t a = 0; a < m; ++a) {
      for (size_t c = a + 1; c < m; ++c) {
        const Rigid3d& wa = scene.WorldFromCam(a);
        const Rigid3d& wc = scene.WorldFromCam(c);
        const Eigen::Vector3d va = -wa.rotation.col(2), vc = -wc.rotation.col(2);
        const double hfov =
            2.0 *
            std::atan(0.5 * scene.rig.cameras[a].geometry.width *
                      scene.rig.cameras[a].geometry.pixel_size_mm /
                      PinholeOf(scene.rig.cameras[a].interior, scene.rig.cameras[a].geometry).f);
        if (std::acos(std::clamp(va.dot(vc), -1.0, 1.0)) >= hfov) continue;
        const Eigen::Vector3d origin = 0.5 * (wa.translation + wc.translation);
        const Eigen::Vector3d right = wa.rotation.col(0) + wc.rotation.col(0);
        int made = 0;
        for (int attempt = 0; made < options.poses_per_pair && attempt < 8 * options.poses_per_pair;
             ++attempt) {
          // A direction near the bisector, jittered by up to a tenth of the view.
          const Eigen::Vector3d up = wa.rotation.col(1) + wc.rotation.col(1);
          const Eigen::Vector3d dir =
              ((va + vc).normalized() + random.Uniform(-0.1, 0.1) * right.normalized() +
               random.Uniform(-0.1, 0.1) * up.normalized())
                  .normalized();
          const double tx = tilt(0.5), ty = tilt(0.5), rz = roll();
          for (double d = 2.0 * extent.x(); d < 60.0 * extent.x(); d *= 1.1) {
            const Rigid3d pose = BoardPose(b, origin + d * dir, dir, right, tx, ty, rz);
            if (sees(a, pose) && sees(c, pose)) {
              epochs.push_back({"", pose, {static_cast<int>(a), static_cast<int>(c)}});
              ++made;
              break;
            }
          }
        }
      }
    }
    for (size_t e = 0; e < epochs.size(); ++e) epochs[e].id = fmt::format("e{:04d}", e);
    std::vector<EpochPoints> points;
    for (const BoardEpoch& epoch : epochs) {
      EpochPoints per_camera;
      for (size_t c = 0; c < m; ++c) {
        per_camera.push_back(VisibleBoardCorners(options, scene.rig.cameras[c],
                                                 scene.WorldFromCam(c), epoch.world_from_board));
      }
      points.push_back(std::move(per_camera));
    }
    scene.batches.push_back(std::move(epochs));
    scene.corners.push_back(std::move(points));
  }
  return scene;
}

Expected<cv::Mat> RenderBoardImage(const BoardOptions& board, const SimCamera& camera,
                                   const Rigid3d& world_from_cam, const Rigid3d& world_from_board,
                                   const RenderOptions& options, uint64_t seed) {
  if (const Status s = board.Validate(); !s.ok()) return s.failure();
  const BoardSampler sampler(board, camera, world_from_cam, world_from_board, options);
  return RenderReflectance(
      camera.geometry, options, seed,
      [&sampler](double col, double row, bool* edge) { return sampler.Sample(col, row, edge); });
}

std::string FormatBoardTruthJson(const BoardScene& scene, const DatasetOptions& options) {
  const BoardOptions& b = scene.options.board;
  json doc;
  doc["format"] = kTruthFormat;
  doc["seed"] = scene.options.seed;
  doc["master"] = scene.rig.master;
  doc["image_format"] = ImageFormatExtension(options.format);
  doc["target"] = fmt::format("chessboard:{}x{}:{:g}", b.columns, b.rows, b.square_mm);
  doc["board"] = {{"columns", b.columns}, {"rows", b.rows}, {"square_mm", b.square_mm}};
  doc["cameras"] = TruthCameras(scene.rig);
  doc["sessions"] = json::array();
  for (size_t bi = 0; bi < scene.batches.size(); ++bi) {
    json epochs = json::array();
    for (size_t e = 0; e < scene.batches[bi].size(); ++e) {
      const BoardEpoch& epoch = scene.batches[bi][e];
      const Rigid3d& wb = epoch.world_from_board;
      json images = json::array();
      for (size_t c = 0; c < scene.rig.cameras.size(); ++c) {
        json corners = json::array();
        for (const TrueImagePoint& p : scene.corners[bi][e][c]) {
          corners.push_back(
              {{"code", FormatExternalCode(p.code)}, {"col", p.pixel.x()}, {"row", p.pixel.y()}});
        }
        images.push_back({{"camera", c},
                          {"image", fmt::format("s{}/{}/cam{}.{}", bi + 1, epoch.id, c,
                                                ImageFormatExtension(options.format))},
                          {"world_from_cam", TruthExterior(scene.WorldFromCam(c))},
                          {"corners", corners}});
      }
      epochs.push_back({{"id", epoch.id},
                        {"meant_for", epoch.meant_for},
                        {"world_from_board", TruthExterior(wb)},
                        {"images", images}});
    }
    doc["sessions"].push_back({{"name", fmt::format("s{}", bi + 1)}, {"epochs", epochs}});
  }
  return doc.dump(1) + "\n";
}

Expected<DatasetSummary> WriteBoardDataset(const BoardScene& scene,
                                           const std::filesystem::path& dir,
                                           const DatasetOptions& options) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  if (const Status s = PrepareDatasetDirectory(dir); !s.ok()) return s.failure();
  DatasetSummary summary;
  summary.dir = dir;
  summary.sessions = scene.batches.size();
  const size_t m = scene.rig.cameras.size();
  summary.points_per_camera.assign(m, 0);
  summary.images_with_points.assign(m, 0);
  size_t total_epochs = 0;
  for (const auto& batch : scene.batches) total_epochs += batch.size();
  for (size_t bi = 0; bi < scene.batches.size(); ++bi) {
    const std::filesystem::path session = dir / fmt::format("s{}", bi + 1);
    for (size_t e = 0; e < scene.batches[bi].size(); ++e) {
      ++summary.epochs;
      for (size_t c = 0; c < m; ++c) {
        const size_t n = scene.corners[bi][e][c].size();
        summary.points_per_camera[c] += n;
        summary.images_with_points[c] += n > 0;
        summary.image_points += n;
      }
      if (!options.write_images) continue;
      const Rigid3d& board = scene.batches[bi][e].world_from_board;
      const Status s = WriteRenderedEpoch(
          session, scene.batches[bi][e].id, e, scene.rig, options, [&](size_t c) {
            return RenderBoardImage(scene.options.board, scene.rig.cameras[c],
                                    scene.WorldFromCam(c), board, options.render,
                                    FrameSeed(scene.options.seed, bi, e, c));
          });
      if (!s.ok()) return s.failure();
      summary.images += m;
      if (options.on_epoch) options.on_epoch(summary.images / m, total_epochs);
    }
  }
  if (const Status s =
          WriteFileAtomically(dir / "truth.json", FormatBoardTruthJson(scene, options));
      !s.ok()) {
    return s.failure();
  }
  return summary;
}

}  // namespace rigcal
