// SPDX-License-Identifier: Apache-2.0
#pragma once
// Exports of a calibration for other tools (docs/formats.md, "Exports"): OpenCV
// FileStorage YAML, ROS camera_info, Kalibr camchain, COLMAP rig config and
// mrcal cameramodels. Every export is converted from result.json's model,
// never re-estimated from the images:
//  - frames: each camera's OpenCV frame from the master's, x_i = R x_0 + t
//    (frames.h), translations in mm, or metres where the format says so
//    (ROS extrinsics, Kalibr, COLMAP);
//  - intrinsics and distortion: the target's pinhole model fitted to rigcal's
//    projection over the whole image (pinhole_fit.h), its RMS and maximum
//    error written into the export (a key where the format has room, a
//    comment otherwise).
//
// Building an export (MakeExportRig) is separate from formatting it
// (FormatExport) and writing it (WriteExport), so tests can format a rig
// whose conventions they changed and show that the readers notice.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/export/pinhole_fit.h"
#include "calib/model/rigid3.h"
#include "calib/result/result.h"
#include "util/expected.h"

namespace rigcal {

enum class ExportFormat { kOpenCv, kRos, kKalibr, kColmap, kMrcal };

inline constexpr std::string_view kExportFormatNames = "opencv, ros, kalibr, colmap, mrcal";
Expected<ExportFormat> ParseExportFormat(std::string_view name);
std::string_view ExportFormatName(ExportFormat format);
// A folder of files (ros, mrcal) rather than one file.
bool IsDirectoryExport(ExportFormat format);
// The name an export gets beside result.json, or inside a folder given as
// --out: opencv.yaml, ros/, camchain.yaml, rig_config.json, mrcal/.
std::string_view DefaultExportName(ExportFormat format);

// "opencv, kalibr" -> formats, in order, each once; the error names the bad one.
Expected<std::vector<ExportFormat>> ParseExportFormatList(std::string_view list);

struct ExportOptions {
  ExportFormat format = ExportFormat::kOpenCv;
  bool opencv_rational = false;  // opencv: OpenCV's 8-coefficient model instead of 5
  PinholeFitOptions fit;
};

// The distortion model a format carries: opencv 5 (or 8), ros plumb_bob 5,
// kalibr radtan 4, colmap OPENCV 4, mrcal OPENCV8.
DistortionModel ExportDistortionModel(const ExportOptions& options);

struct ExportCamera {
  int index = 0;
  int width = 0;
  int height = 0;
  // The pinhole fit; for a camera the format holds exactly (below), the
  // camera's own opencv parameters with fit error 0 and termination "EXACT".
  PinholeFit fit;
  // A kannala-brandt or double-sphere camera that the format writes in its
  // own fisheye model, exactly (no fit): its interior.
  std::optional<CameraInterior> exact_lens;
  Rigid3d cam_from_master;  // OpenCV frames, mm: x_i = R x_0 + t
  // The other cameras whose images overlap this one's (Kalibr's
  // cam_overlaps): a point seen at the centre of one of this camera's 16 x 9
  // image cells, 1, 2, 5 or 20 m away, lands in theirs, or one of theirs in
  // this one's. Indices, ascending.
  std::vector<int> overlaps;
};

struct ExportRig {
  int master = 0;
  std::vector<ExportCamera> cameras;  // by index
};

// Whether `format` holds a camera of lens model `model` exactly in a
// fisheye model of its own (docs/formats.md, "Exports"): kannala-brandt in
// opencv (fisheye), ros (equidistant), kalibr (pinhole-equi) and colmap
// (OPENCV_FISHEYE); double-sphere in kalibr (ds-none).
bool HoldsLensExactly(ExportFormat format, LensModelId model);

// With `format`, each camera that the format holds exactly (above) is
// written so; every other camera gets `model`'s pinhole fit. A lens that no
// pinhole holds (rays past 90° off its axis over a tenth of the image) is
// refused in one line naming the formats that take it.
Expected<ExportRig> MakeExportRig(const CalibrationResult& result, DistortionModel model,
                                  const PinholeFitOptions& fit = {},
                                  std::optional<ExportFormat> format = std::nullopt);

struct ExportFile {
  std::string name;  // plain file name
  std::string text;
};

// The export's files: one for opencv, kalibr, colmap; the folder's files for
// ros and mrcal.
Expected<std::vector<ExportFile>> FormatExport(const ExportRig& rig, ExportFormat format);

// Writes the files atomically. For opencv, kalibr and colmap `out` is the
// file, or a folder to write DefaultExportName into. For ros and mrcal `out`
// is the folder, replaced whole (one rename) when it exists and holds only
// what an export of that format writes; a folder holding anything else is
// refused. Returns the path written.
Expected<std::filesystem::path> WriteExport(const std::filesystem::path& out, ExportFormat format,
                                            const std::vector<ExportFile>& files);

// MakeExportRig, FormatExport and WriteExport in one, for the command line
// and the daemon. The rig is returned for its fit figures.
Expected<ExportRig> ExportCalibration(const CalibrationResult& result, const ExportOptions& options,
                                      const std::filesystem::path& out);

// A fit whose maximum error exceeds this is a warning (docs/formats.md).
inline constexpr double kFitWarningPx = 0.1;

// The warnings an export's fits call for, one line per camera and cause,
// without a prefix: a maximum error above kFitWarningPx, pixels where
// rigcal's distortion folds the image over (left out of the fit).
std::vector<std::string> ExportFitWarnings(const ExportRig& rig, ExportFormat format);

// An export fitted and formatted, in memory, to be written beside a
// result.json under DefaultExportName. The opencv export uses its
// 5-coefficient model.
struct PreparedExport {
  ExportFormat format = ExportFormat::kOpenCv;
  ExportRig rig;  // for its fit figures
  std::vector<ExportFile> files;
};

// The exports of the daemon and of `rigcal capture --calibrate`, in two
// steps so that what can fail on the calibration itself (a fit that
// diverges) is done before any file is replaced: PrepareExports fits and
// formats every format; WriteExportsBeside writes each atomically beside
// `result_path` (opencv.yaml, ros/, camchain.yaml, rig_config.json, mrcal/),
// replacing the previous run's, and returns the paths written, in order.
Expected<std::vector<PreparedExport>> PrepareExports(const CalibrationResult& result,
                                                     const std::vector<ExportFormat>& formats);
Expected<std::vector<std::filesystem::path>> WriteExportsBeside(
    const std::filesystem::path& result_path, const std::vector<PreparedExport>& exports);

}  // namespace rigcal
