// SPDX-License-Identifier: Apache-2.0
// rigcal export: result.json -> a calibration for OpenCV, ROS, Kalibr, COLMAP
// or mrcal (docs/formats.md, "Exports"), with each camera's model-fit error.

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <ostream>

#include "calib/export/export.h"
#include "calib/result/result.h"
#include "tools/rigcal/command.h"
#include "util/checked_file.h"

namespace rigcal::cli {

void PrintExportFits(const ExportRig& rig, ExportFormat format, Io io) {
  for (const ExportCamera& camera : rig.cameras) {
    io.out << fmt::format("{} cam{}: {} fit RMS {:.4f} px, max {:.4f} px ({} coefficients)\n",
                          ExportFormatName(format), camera.index,
                          DistortionModelName(camera.fit.camera.model), camera.fit.rms_px,
                          camera.fit.max_px, NumDistortionCoefficients(camera.fit.camera.model));
  }
  for (const std::string& warning : ExportFitWarnings(rig, format)) {
    io.err << "rigcal export: warning: " << warning << '\n';
  }
}

int RunExportCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Writes a calibration (result.json) for another tool: opencv (FileStorage YAML), ros "
      "(camera_info YAMLs + extrinsics.yaml), kalibr (camchain.yaml), colmap (rig_config.json) "
      "or mrcal (cam<i>.cameramodel). Each camera's model is fitted to rigcal's projection over "
      "the whole image; the fit's RMS and maximum are printed and written into the export.",
      "export");
  std::string format_name, result_path, out, opencv_model = "plumb_bob";
  app.add_option("--format", format_name, "opencv, ros, kalibr, colmap or mrcal")
      ->required()
      ->check(CLI::IsMember({"opencv", "ros", "kalibr", "colmap", "mrcal"}));
  app.add_option("result", result_path, "result.json of rigcal calibrate")->required();
  app.add_option("--out", out,
                 "file to write (opencv, kalibr, colmap; a folder gets opencv.yaml, "
                 "camchain.yaml or rig_config.json) or folder (ros, mrcal)")
      ->required();
  app.add_option("--opencv-model", opencv_model,
                 "opencv: plumb_bob (k1 k2 p1 p2 k3) or rational (k1..k6, p1, p2)")
      ->check(CLI::IsMember({"plumb_bob", "rational"}))
      ->capture_default_str();
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;

  if (const Status s = RefuseOutputOverInput("--out", out, {{"result", result_path}}); !s.ok()) {
    io.err << "rigcal export: " << s.error() << '\n';
    return kExitUsage;
  }
  ExportOptions options;
  options.format = *ParseExportFormat(format_name);
  options.opencv_rational = opencv_model == "rational";
  const auto result = ReadCalibrationResult(result_path);
  if (!result.ok()) {
    io.err << "rigcal export: " << result.error() << '\n';
    return kExitFailed;
  }
  const auto rig = ExportCalibration(*result, options, out);
  if (!rig.ok()) {
    io.err << "rigcal export: " << result_path << ": " << rig.error() << '\n';
    return kExitFailed;
  }
  PrintExportFits(*rig, options.format, io);
  io.out << fmt::format("wrote {} export of {} cameras to {}\n", format_name, rig->cameras.size(),
                        out);
  if (options.format == ExportFormat::kColmap) {
    // COLMAP groups a rig's images by their prefix (the camera) and the rest
    // of their name (the frame); rigcal stores SESSION/EPOCH/cam<i>.<ext>.
    io.out << "COLMAP names a rig's images cam<i>/<frame>; to lay out rigcal's epochs so, for a "
              "folder of sessions SESSIONS:\n"
              "  for f in SESSIONS/*/e*/cam*.*; do c=$(basename \"$f\"); "
              "e=$(basename \"$(dirname \"$f\")\"); s=$(basename \"$(dirname \"$(dirname "
              "\"$f\")\")\"); mkdir -p images/\"${c%.*}\"; ln -s \"$(realpath \"$f\")\" "
              "\"images/${c%.*}/${s}_${e}.${c##*.}\"; done\n"
              "  (docs/formats.md, Exports: colmap)\n";
  }
  return kExitOk;
}

}  // namespace rigcal::cli
