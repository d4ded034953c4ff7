// SPDX-License-Identifier: Apache-2.0
// rigcal simulate and rigcal demo: synthetic datasets from calib/sim.
#include <fmt/format.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <ostream>
#include <thread>

#include "calib/board/board.h"
#include "calib/model/lens_models.h"
#include "calib/sim/board_scene.h"
#include "calib/sim/dataset.h"
#include "calib/sim/scene.h"
#include "calib/sim/unsurveyed.h"
#include "image/image_file.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/option_checks.h"
#include "util/progress.h"

namespace rigcal::cli {
namespace {

namespace fs = std::filesystem;

// Bounds of the scene's sizes: past them a run only exhausts memory.
constexpr int kMaxSimCameras = 64;
constexpr int kMaxSimImageSide = 16384;

struct SimulateArgs {
  std::string out;
  SceneOptions scene;
  DatasetOptions dataset;
  std::string format = "png";
  std::string layout_file;
  std::string model = "fraser";
  double hfov_deg = 60.0;
  // --unsurveyed: "hand" or "sheets"; empty for a surveyed field.
  std::string unsurveyed;
  UnsurveyedOptions room;
  std::string sheet = "2x2";
  double fold_sigma_deg = 3.0;
  bool no_scale_bar = false;
};

void AddUnsurveyedOptions(CLI::App& app, SimulateArgs& a) {
  app.add_option(
         "--unsurveyed", a.unsurveyed,
         "hand|sheets: a room nobody surveyed (docs/unsurveyed-fields.md). field.csv is "
         "the nominal field (plane rows), field_truth.csv where the markers hang: each "
         "marker placed by hand, or the markers printed on sheets that each move and "
         "turn as a whole; the walls' angles unknown; a scale bar; no floor unless --floor-rows "
         "is given (default: a surveyed field)")
      ->check(CLI::IsMember({"hand", "sheets"}));
  app.add_option("--marker-sigma-mm", a.room.sigma_in_mm,
                 "--unsurveyed: each marker's (sheet's) offset within its plane, sigma")
      ->capture_default_str();
  app.add_option("--marker-sigma-n-mm", a.room.sigma_across_mm,
                 "--unsurveyed: each marker's (sheet's) offset across its plane, sigma")
      ->capture_default_str();
  app.add_option("--marker-turn-deg", a.room.sigma_turn_deg,
                 "--unsurveyed: each marker's (sheet's) turn about the plane's normal, sigma")
      ->capture_default_str();
  app.add_option("--sheet", a.sheet, "--unsurveyed sheets: markers per sheet, COLSxROWS")
      ->capture_default_str();
  app.add_option("--fold-sigma-deg", a.fold_sigma_deg,
                 "--unsurveyed: the walls' angles off 90 deg, sigma")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 20.0));
  app.add_option("--bar-sigma-mm", a.room.bar_sigma_mm,
                 "--unsurveyed: how well the scale bar is measured, sigma")
      ->capture_default_str();
  app.add_flag("--no-scale-bar", a.no_scale_bar,
               "--unsurveyed: no measured distance; the scale comes from the nominal positions");
}

void AddSceneOptions(CLI::App& app, SimulateArgs& a) {
  SceneOptions& s = a.scene;
  app.add_option("--seed", s.seed, "seed of everything random")->capture_default_str();
  app.add_option("--cameras", s.rig.num_cameras, "cameras in the ring (any m >= 1)")
      ->capture_default_str()
      ->check(Within(1, kMaxSimCameras));
  app.add_option("--layout", a.layout_file,
                 "rig layout CSV: x_mm,y_mm,z_mm,heading_deg,tilt_deg[,roll_deg] per camera "
                 "(replaces the ring; default: the ring)");
  app.add_option("--ring-radius-mm", s.rig.ring_radius_mm, "radius of the ring of cameras")
      ->capture_default_str();
  app.add_option("--width", s.rig.geometry.width, "image width (px)")
      ->capture_default_str()
      ->check(Within(16, kMaxSimImageSide));
  app.add_option("--height", s.rig.geometry.height, "image height (px)")
      ->capture_default_str()
      ->check(Within(16, kMaxSimImageSide));
  app.add_option("--pixel-size-mm", s.rig.geometry.pixel_size_mm, "pixel pitch s")
      ->capture_default_str()
      ->check(Above(0, 1));
  app.add_option("--hfov-deg,--fov", s.rig.interior.hfov_deg,
                 "horizontal field of view (deg; up to 250 for kannala-brandt and double-sphere)")
      ->capture_default_str();
  app.add_option("--model", a.model,
                 "the cameras' lens model: " + LensModelNames() +
                     " (docs/camera-model.md); truth.json names it")
      ->capture_default_str();
  app.add_option("--batches", s.network.num_batches, "sessions (batches), s1, s2, ...")
      ->capture_default_str()
      ->check(Within(1, 100));
  app.add_option("--min-stations", s.network.min_stations,
                 "fewest stations per batch (drawn from min..max)")
      ->capture_default_str()
      ->check(Within(1, 1000));
  app.add_option("--max-stations", s.network.max_stations, "most stations per batch")
      ->capture_default_str()
      ->check(Within(1, 1000));
  app.add_option("--headings", s.network.headings_per_station, "rig headings per station")
      ->capture_default_str()
      ->check(Within(1, 360));
  app.add_option("--distance-mm", s.field.reference_distance_mm,
                 "distance from the stations' centre to the main wall")
      ->capture_default_str();
  app.add_option("--pitch-mm", s.field.pitch_mm, "grid pitch")
      ->capture_default_str()
      ->check(Above(0, 10000));
  app.add_option("--rows", s.field.wall_rows, "rows of markers on each wall")
      ->capture_default_str()
      ->check(Within(1, 200));
  app.add_option("--floor-rows", s.field.floor_rows, "rows of markers on the floor")
      ->capture_default_str()
      ->check(Within(0, 200));
  app.add_option("--survey-sigma-mm", s.field.survey_sigma_mm, "survey noise in field.csv")
      ->capture_default_str();
  app.add_option("--format", a.format, "image format")
      ->check(CLI::IsMember({"png", "jpg", "pgm"}))
      ->capture_default_str();
  app.add_option("--noise", a.dataset.render.noise_sigma, "image noise (grey levels)")
      ->capture_default_str();
  app.add_option("--blur-px", a.dataset.render.blur_sigma_px, "optics blur sigma (px)")
      ->capture_default_str();
  app.add_option("--threads", a.dataset.threads, "frames rendered at once")
      ->capture_default_str()
      ->check(Within(1, 64));
}

// Finishes the options from the parsed arguments; false with one line on err.
bool ResolveOptions(SimulateArgs& a, Io io, const std::string& command) {
  // The frames rendered at once are held whole (a float image each, and its
  // 8-bit copy): their memory is said before any is allocated.
  const ImageGeometry& g = a.scene.rig.geometry;
  const double pixels = static_cast<double>(g.width) * g.height;
  if (pixels > kDefaultMaxImagePixels) {
    io.err << fmt::format(
        "rigcal {}: --width {} --height {}: {:.0f} megapixels an image, more than the {} that "
        "rigcal reads (--max-image-pixels)\n",
        command, g.width, g.height, pixels / 1e6, kDefaultMaxImagePixels / 1000000);
    return false;
  }
  const auto model = ParseLensModel(a.model);
  if (!model) {
    io.err << "rigcal " << command << ": --model " << a.model << ": not a lens model ("
           << LensModelNames() << ")\n";
    return false;
  }
  a.scene.rig.interior.model = *model;
  if (!a.layout_file.empty()) {
    auto layout = ReadLayoutFile(a.layout_file);
    if (!layout.ok()) {
      io.err << "rigcal " << command << ": " << layout.error() << '\n';
      return false;
    }
    a.scene.rig.layout = std::move(layout).value();
  }
  if (!a.unsurveyed.empty()) {
    a.room.placement = a.unsurveyed == "sheets" ? Placement::kPrintedSheets : Placement::kByHand;
    a.room.scale_bar = !a.no_scale_bar;
    a.room.seed = a.scene.seed;
    int columns = 0, rows = 0;
    char x = 0, rest = 0;
    if (std::sscanf(a.sheet.c_str(), "%d%c%d%c", &columns, &x, &rows, &rest) != 3 || x != 'x') {
      io.err << "rigcal " << command << ": --sheet " << a.sheet
             << ": not COLSxROWS (markers per sheet, e.g. 2x2)\n";
      return false;
    }
    a.room.sheet_columns = columns;
    a.room.sheet_rows = rows;
    if (const Status s = a.room.Validate(); !s.ok()) {
      io.err << "rigcal " << command << ": --unsurveyed: " << s.error() << '\n';
      return false;
    }
    TurnWallFolds(&a.scene.field, a.fold_sigma_deg, a.scene.seed);
  }
  a.dataset.format = a.format == "jpg"   ? ImageFormat::kJpeg
                     : a.format == "pgm" ? ImageFormat::kPgm
                                         : ImageFormat::kPng;
  return true;
}

int RunSimulation(SimulateArgs& a, Io io, const std::string& command) {
  const auto start = std::chrono::steady_clock::now();
  auto scene = MakeSyntheticScene(a.scene);
  if (!scene.ok()) {
    io.err << "rigcal " << command << ": " << scene.error() << '\n';
    return kExitFailed;
  }
  if (!a.unsurveyed.empty()) {
    if (const auto room = MakeUnsurveyedRoom(&*scene, a.room); !room.ok()) {
      io.err << "rigcal " << command << ": --unsurveyed: " << room.error() << '\n';
      return kExitFailed;
    }
  }
  Progress progress(io.out, "rigcal " + command, IsTerminal(io.out));
  DatasetOptions dataset = a.dataset;
  if (dataset.write_images) progress.Step("rendering");
  dataset.on_epoch = [&](size_t done, size_t total) { progress.Count(done, total, "epochs"); };
  auto summary = WriteDataset(*scene, a.out, dataset);
  progress.Finish();
  if (!summary.ok()) {
    io.err << "rigcal " << command << ": " << summary.error() << '\n';
    return kExitFailed;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const DatasetSummary& s = *summary;
  io.out << fmt::format(
      "{}: {} sessions, {} epochs, {} images ({}x{}, {}), field of {} markers ({} coded) on {} "
      "planes\n",
      s.dir.string(), s.sessions, s.epochs, s.images, a.scene.rig.geometry.width,
      a.scene.rig.geometry.height, a.format, s.markers, s.coded_markers,
      scene->field.planes.size());
  for (size_t c = 0; c < s.points_per_camera.size(); ++c) {
    io.out << fmt::format("  cam{}: {} visible markers in {} of {} epochs\n", c,
                          s.points_per_camera[c], s.images_with_points[c], s.epochs);
  }
  if (const auto& placement = scene->field.placement) {
    const Field& nominal = scene->field.surveyed;
    io.out << fmt::format(
        "  unsurveyed: field.csv holds {} plane rows on {} planes{}, placed {} (sigma {:g} mm "
        "in, {:g} mm across, {:g} deg turn), walls' angles off by {:g} deg sigma; "
        "field_truth.csv where they hang\n",
        nominal.markers.size(), nominal.planes.size(),
        nominal.distances.empty()
            ? std::string(", no scale bar")
            : fmt::format(", a scale bar of {:.2f} mm", nominal.distances.front().length_mm),
        placement->method == "hand"
            ? std::string("by hand")
            : fmt::format("on sheets of {}x{}", placement->sheet_columns, placement->sheet_rows),
        placement->sigma_in_mm, placement->sigma_across_mm, placement->sigma_turn_deg,
        a.fold_sigma_deg);
  }
  io.out << fmt::format(
      "  {} true image points in truth.json; written in {:.1f} s\n"
      "  calibrate with: rigcal calibrate --field {} --sessions {}{} --out result.json\n"
      "  then compare with the truth: rigcal compare result.json {}\n",
      s.image_points, seconds, (s.dir / "field.csv").string(), s.dir.string(),
      scene->field.placement ? " --survey-out survey.csv" : "", (s.dir / "truth.json").string());
  return kExitOk;
}

// `rigcal simulate --target chessboard:...`: the rig stands, the board moves.
int RunBoardSimulation(SimulateArgs& a, const BoardSceneOptions& board_options,
                       const std::string& target, Io io) {
  const auto start = std::chrono::steady_clock::now();
  BoardSceneOptions o = board_options;
  o.rig = a.scene.rig;
  o.seed = a.scene.seed;
  o.batches = a.scene.network.num_batches;
  auto scene = MakeBoardScene(o);
  if (!scene.ok()) {
    io.err << "rigcal simulate: " << scene.error() << '\n';
    return kExitFailed;
  }
  Progress progress(io.out, "rigcal simulate", IsTerminal(io.out));
  DatasetOptions dataset = a.dataset;
  if (dataset.write_images) progress.Step("rendering");
  dataset.on_epoch = [&](size_t done, size_t total) { progress.Count(done, total, "epochs"); };
  auto summary = WriteBoardDataset(*scene, a.out, dataset);
  progress.Finish();
  if (!summary.ok()) {
    io.err << "rigcal simulate: " << summary.error() << '\n';
    return kExitFailed;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const DatasetSummary& s = *summary;
  io.out << fmt::format(
      "{}: {} moved before a fixed rig of {} cameras: {} sessions, {} epochs, {} images ({}x{}, "
      "{})\n",
      s.dir.string(), target, scene->rig.cameras.size(), s.sessions, s.epochs, s.images,
      a.scene.rig.geometry.width, a.scene.rig.geometry.height, a.format);
  for (size_t c = 0; c < s.points_per_camera.size(); ++c) {
    io.out << fmt::format("  cam{}: the whole board in {} of {} epochs\n", c,
                          s.images_with_points[c], s.epochs);
  }
  std::string sessions;
  for (size_t b = 1; b <= s.sessions; ++b) {
    sessions += fmt::format(" --epochs {}", (s.dir / fmt::format("s{}", b)).string());
  }
  io.out << fmt::format(
      "  {} true corners in truth.json; written in {:.1f} s\n"
      "  calibrate with: rigcal calibrate --target {}{} --out result.json\n"
      "  then compare with the truth: rigcal compare result.json {}\n",
      s.image_points, seconds, target, sessions, (s.dir / "truth.json").string());
  return kExitOk;
}

}  // namespace

int RunSimulateCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Simulates a calibration dataset: a multi-plane field of coded and common markers, a rig "
      "(default: 8 cameras in a ring), batches of stations with several headings, rendered "
      "epochs (docs/formats.md) with field.csv, field_truth.csv and truth.json. With --target "
      "chessboard:COLSxROWS:SQUARE_MM the rig stands still and a board is moved in front of it "
      "instead (in each camera's view and in the overlap of neighbouring cameras); the field "
      "and station options then do not apply.",
      "simulate");
  SimulateArgs a;
  std::string target;
  BoardSceneOptions board;
  app.add_option("--out", a.out, "output directory (new or empty)")->required();
  app.add_option("--target", target,
                 "chessboard:COLSxROWS:SQUARE_MM: board epochs instead of the field (default: the "
                 "field)");
  app.add_option("--board-poses", board.poses_per_camera,
                 "--target: board poses per batch in each camera's view")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  app.add_option("--pair-poses", board.poses_per_pair,
                 "--target: board poses per batch in the overlap of each pair of cameras")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  AddSceneOptions(app, a);
  AddUnsurveyedOptions(app, a);
  bool no_images = false;
  app.add_flag("--no-images", no_images, "write the field files and truth only");
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  // The ring at standing height sees too little of a floor to place it as
  // an unknown plane.
  if (!a.unsurveyed.empty() && app.count("--floor-rows") == 0) a.scene.field.floor_rows = 0;
  if (!ResolveOptions(a, io, "simulate")) return kExitFailed;
  a.dataset.write_images = !no_images;
  if (!target.empty()) {
    const auto spec = ParseBoardSpec(target);
    if (!spec.ok()) {
      io.err << "rigcal simulate: " << spec.error() << '\n';
      return kExitUsage;
    }
    if (!a.unsurveyed.empty()) {
      io.err << "rigcal simulate: --unsurveyed is a room's; a board (--target) has its own "
                "geometry\n";
      return kExitUsage;
    }
    board.board = {spec->columns, spec->rows, spec->square_mm};
    return RunBoardSimulation(a, board, target, io);
  }
  return RunSimulation(a, io, "simulate");
}

}  // namespace rigcal::cli
