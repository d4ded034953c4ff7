// SPDX-License-Identifier: Apache-2.0
// rigcal calibrate: epoch sessions -> result.json (docs/formats.md) and a summary
// on stdout laid out like the paper's Tables 3 and 4.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>

#include <ostream>
#include <sstream>

#include "calib/adjust/camera_options.h"
#include "calib/board/board.h"
#include "calib/chain/calibration_chain.h"
#include "calib/decode/detect.h"
#include "calib/field/field.h"
#include "calib/ingest/ingest.h"
#include "calib/ingest/session_folders.h"
#include "calib/model/lens_models.h"
#include "calib/report/report.h"
#include "calib/result/result.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/option_checks.h"
#include "tools/rigcal/report_options.h"
#include "util/checked_file.h"
#include "util/progress.h"

namespace rigcal::cli {
namespace {

// The flags of `rigcal calibrate`.
struct CalibrateFlags {
  std::string field_path, target, out_path, method = "rig", check_mode = "all";
  std::vector<std::string> sessions, fixes, models;
  std::string compare_models;
  int master = 0, check_points = 0, threads = 2;
  double pixel_size = 0.0;
  uint64_t max_image_pixels = kDefaultMaxImagePixels;
  bool no_variance = false, no_robust = false, no_batches = false, fixed_control = false;
  bool keep_undetermined = false;
  bool strict = false;
  double holdout_share = 0.0;
  std::string report_path, survey_out;
  ReportOptions report_options;
  std::vector<std::string> export_names;
  // Listed for --help; the command table runs the --daemon variant
  // (daemon_commands.cpp) when the flag is given.
  bool daemon_flag = false;
  std::string socket;

  void AddOptions(CLI::App& app) {
    auto* field_opt = app.add_option(
        "--field", field_path,
        "field file, field.csv: surveyed, or unsurveyed (plane rows, free coded markers, "
        "distances: the field is estimated with the rig; docs/unsurveyed-fields.md) (default: "
        "none; this or --target)");
    auto* target_opt = app.add_option(
        "--target", target, "planar board: chessboard:COLSxROWS:SQUARE_MM (default: none)");
    field_opt->excludes(target_opt);
    app.add_option("--sessions,--epochs", sessions,
                   "a session folder (its epoch folders are one batch), or a folder of sessions "
                   "(each sub-folder one batch, as rigcal capture and rigcald lay them out); "
                   "repeatable. --epochs is docs/formats.md's spelling")
        ->required();
    app.add_option("--method", method, "rig (method B) or single (method A)")
        ->check(CLI::IsMember({"rig", "single"}))
        ->capture_default_str();
    app.add_option("--master", master, "master camera index")->capture_default_str();
    app.add_option("--pixel-size-mm", pixel_size,
                   "pixel pitch when epoch.json does not give it (default: epoch.json's, else 1: "
                   "pixels)")
        ->check(Above(0, 1));
    app.add_option("--max-image-pixels", max_image_pixels,
                   "refuse images whose header declares more pixels (checked before decoding)")
        ->default_val(kDefaultMaxImagePixels)
        ->capture_default_str()
        ->check(Within(1, 1e12));
    app.add_option("--check-points", check_points, "withhold K common markers as check points")
        ->capture_default_str();
    app.add_option("--check-mode", check_mode,
                   "all: intersect from every image; pairs: stereo pairs of one camera")
        ->check(CLI::IsMember({"all", "pairs"}))
        ->capture_default_str();
    app.add_option("--model", models,
                   "lens model: kannala-brandt (all cameras) or 3:double-sphere (camera 3); "
                   "repeatable, later ones win; one of " +
                       LensModelNames() + " (default: fraser; docs/camera-model.md)");
    app.add_option(
        "--compare-models", compare_models,
        "fit each of these lens models on the same observations first (e.g. "
        "fraser,opencv,kannala-brandt,double-sphere): per camera sigma and residual "
        "RMS by distance from the principal point, and the model it would pick (default: "
        "none)");
    app.add_option("--fix", fixes,
                   "hold interior parameters fixed, by the names of the camera's lens model: "
                   "b1,b2 (all cameras) or 3:k2 (camera 3); repeatable (default: none fixed)");
    app.add_flag("--fixed-control", fixed_control,
                 "hold every control point at its surveyed coordinates, even where field.csv gives "
                 "sigma_mm (by default those are weighted observations, adjusted with the rest)");
    app.add_flag("--no-variance-components", no_variance,
                 "one common weight instead of one per camera");
    app.add_flag("--no-robust", no_robust, "no down-weighting or rejection of gross errors");
    app.add_flag("--no-batches", no_batches, "skip the per-batch analysis of several sessions");
    app.add_option("--holdout-epochs", holdout_share,
                   "share of the epochs (0 to 0.5, every 1/SHARE-th in capture order) kept out "
                   "of the solve; each of their images is resected with the calibrated interior "
                   "and the RMS printed beside sigma0 (and kept in result.json)")
        ->check(Within(0.0, 0.5))
        ->capture_default_str();
    app.add_flag("--strict", strict,
                 "exit 1 when the verdict (printed at the end, the report's thresholds) is FAIL; "
                 "the result is written all the same");
    app.add_flag("--keep-undetermined", keep_undetermined,
                 "write the result of a solve that did not converge or that the data do not "
                 "determine (by default such a run fails and writes nothing)");
    app.add_option("--threads", threads, "solver threads")
        ->check(Within(1, 256))
        ->capture_default_str();
    app.add_option("--out", out_path,
                   "result.json to write (and beside it RESULT.residuals.json, what rigcal report "
                   "needs)")
        ->required();
    app.add_option("--survey-out", survey_out,
                   "with an unsurveyed --field: write the field as found, a surveyed field file "
                   "with each point's sigma, usable as --field later (default: none)");
    app.add_option("--report", report_path,
                   "also write the HTML report (rigcal report) here (default: none)");
    AddReportOptions(app, &report_options);
    app.add_option("--export", export_names,
                   std::string("also write the calibration for another tool beside --out, as "
                               "rigcal export names it (") +
                       std::string(kExportFormatNames) +
                       "); repeatable, or FORMAT,FORMAT (default: none)");
    app.add_flag("--daemon", daemon_flag,
                 "ask a running rigcald to calibrate its stored epochs instead (see 'rigcal "
                 "calibrate --daemon --help')");
    app.add_option("--socket", socket,
                   "--daemon: rigcald's control socket (default: /run/rigcal/control.sock)");
  }
};

// The flags checked that the parser cannot, and --export's formats read
// into the chain: kExitOk, or kExitUsage or kExitFailed with the message
// written.
int CheckCalibrateFlags(const CalibrateFlags& flags, Io io, CalibrationChainOptions* chain) {
  if (flags.field_path.empty() && flags.target.empty()) {
    io.err << "rigcal calibrate: give --field FILE or --target BOARD\n";
    return kExitUsage;
  }
  // Repeated, or a list as rigcal capture and rigcald.conf take it.
  for (const std::string& list : flags.export_names) {
    const auto formats = ParseExportFormatList(list);
    if (!formats.ok()) {
      io.err << "rigcal calibrate: --export " << formats.error() << '\n';
      return kExitUsage;
    }
    for (const ExportFormat format : *formats) {
      if (std::find(chain->exports.begin(), chain->exports.end(), format) == chain->exports.end())
        chain->exports.push_back(format);
    }
  }
  // Said in the option's words before anything is read (the chain checks
  // it again, for callers without a command line).
  // No output over an input, and none over a file that is not of its kind
  // (the issue of a field, an image or another tool's file given as --out).
  const auto refused = [&](const Status& s) {
    io.err << "rigcal calibrate: " << s.error() << '\n';
    return kExitUsage;
  };
  if (const Status s =
          RefuseOutputOverInput("--out", flags.out_path, {{"--field", flags.field_path}});
      !s.ok())
    return refused(s);
  if (const Status s =
          RefuseOutputOverInput("--report", flags.report_path,
                                {{"--field", flags.field_path}, {"--out", flags.out_path}});
      !s.ok())
    return refused(s);
  if (const Status s = RefuseOutputOverInput("--survey-out", flags.survey_out,
                                             {{"--field", flags.field_path},
                                              {"--out", flags.out_path},
                                              {"--report", flags.report_path}});
      !s.ok())
    return refused(s);
  if (const Status s = CheckWritable(flags.out_path); !s.ok()) {
    io.err << "rigcal calibrate: --out " << s.error() << '\n';
    return kExitFailed;
  }
  if (const Status s = RefuseToReplaceForeign(flags.out_path, kCalibrationFormat,
                                              "a rigcal result (rigcal.calibration/1)");
      !s.ok())
    return refused(s);
  if (!flags.report_path.empty()) {
    if (const Status s = CheckReportPath(flags.report_path); !s.ok()) return refused(s);
  }
  if (!flags.survey_out.empty()) {
    if (const Status s = CheckWritable(flags.survey_out); !s.ok()) {
      io.err << "rigcal calibrate: --survey-out " << s.error() << '\n';
      return kExitFailed;
    }
    if (const Status s = CheckFieldFileOut(flags.survey_out); !s.ok()) return refused(s);
  }
  return kExitOk;
}

// --target: the board's corners, found with OpenCV.
int BoardControlAndSource(const CalibrateFlags& flags, const ImageLimits& limits, Io io,
                          CalibrationChainOptions* chain,
                          std::unordered_map<uint16_t, ControlPoint>* control,
                          std::unique_ptr<ImagePointSource>* source) {
  const auto board = ParseBoardSpec(flags.target);
  if (!board.ok()) {
    io.err << "rigcal calibrate: " << board.error() << '\n';
    return kExitUsage;
  }
  *control = BoardControlPoints(*board);
  *source = std::make_unique<ChessboardSource>(*board, limits);
  chain->planar_target = true;
  return kExitOk;
}

// --field: its surveyed markers, from the stored detections or decoded.
int FieldControlAndSource(const CalibrateFlags& flags, const ImageLimits& limits, Io io,
                          CalibrationChainOptions* chain,
                          std::unordered_map<uint16_t, ControlPoint>* control,
                          std::unique_ptr<ImagePointSource>* source) {
  IngestOptions& ingest = chain->ingest;
  const auto field = ReadFieldFile(flags.field_path);
  if (!field.ok()) {
    io.err << field.error() << '\n';
    return kExitFailed;
  }
  *control = ControlPointsFromField(*field);
  if (!field->surveyed()) {
    // The self-calibration: the field's points and planes are unknowns.
    if (flags.check_points > 0) {
      io.err << RequireSurveyed(*field, flags.field_path,
                                "check points need surveyed coordinates (--check-points)")
                    .error()
             << '\n';
      return kExitUsage;
    }
    chain->unsurveyed_field = *field;
    chain->survey_out = flags.survey_out;
  } else if (!flags.survey_out.empty()) {
    io.err << "rigcal calibrate: --survey-out: " << flags.field_path
           << " is surveyed already; --survey-out writes an unsurveyed field as found\n";
    return kExitUsage;
  }
  TakeCodesFrom(*field, &ingest);
  if (flags.fixed_control) {
    for (auto& entry : *control) entry.second.sigma_mm.reset();
  }
  if (control->empty()) {
    io.err << flags.field_path << ": no common marker with surveyed coordinates or on a plane\n";
    return kExitFailed;
  }
  // Images without stored detections are decoded on the fly, as rigcal
  // decode does.
  *source = std::make_unique<StoredOrDecoded>(
      [field = *field](const cv::Mat& gray, const std::string&) -> Expected<SourcedPoints> {
        auto detections = DetectMarkers(gray, field);
        if (!detections.ok()) return detections.failure();
        SourcedPoints out;
        for (const MarkerDetection& m : detections->markers) {
          if (m.code) out.points.push_back({*m.code, m.pixel});
        }
        for (const MarkerDetection& m : detections->rejected)
          out.refused.emplace_back(m.internal, m.why);
        if (out.points.empty() && !detections->rejected.empty()) {
          out.note = NoneLabelledNote(detections->rejected.size() + detections->unlabelled.size(),
                                      detections->rejected.front().why);
        }
        return out;
      },
      limits);
  return kExitOk;
}

// The sessions of every --sessions folder, a folder of sessions said so.
int AddSessions(const CalibrateFlags& flags, Io io, IngestOptions* ingest) {
  for (const std::string& s : flags.sessions) {
    const auto found = FindSessions(s);
    if (!found.ok()) {
      io.err << "rigcal calibrate: " << found.error() << '\n';
      return kExitFailed;
    }
    if (found->holds_sessions) {
      std::string names;
      for (const auto& session : found->sessions) {
        names += (names.empty() ? "" : ", ") + session.filename().string();
      }
      io.out << s << ": a folder of " << found->sessions.size()
             << " session(s), each one batch: " << names;
      if (!found->skipped.empty()) {
        io.out << " (not sessions, skipped: ";
        for (size_t k = 0; k < found->skipped.size(); ++k) {
          io.out << (k ? ", " : "") << found->skipped[k];
        }
        io.out << ')';
      }
      io.out << '\n';
    }
    ingest->sessions.insert(ingest->sessions.end(), found->sessions.begin(), found->sessions.end());
  }
  return kExitOk;
}

// The adjustment's options and the outputs; `flags` outlives the chain.
void SetChainOptions(const CalibrateFlags& flags, CalibrationChainOptions* chain) {
  CalibrateOptions& options = chain->calibrate;
  options.adjustment.method = flags.method == "rig" ? Method::kRig : Method::kSingle;
  options.adjustment.master = flags.master;
  options.adjustment.variance_components = !flags.no_variance;
  options.adjustment.robust = !flags.no_robust;
  options.adjustment.num_threads = flags.threads;
  options.check_points = flags.check_points;
  options.check_mode =
      flags.check_mode == "pairs" ? CheckPointMode::kStereoPairs : CheckPointMode::kAllImages;
  options.batch_stability = !flags.no_batches;
  // Which cameras there are is known once the sessions are read.
  chain->fit_options = [&fixes = flags.fixes, &models = flags.models](
                           const CalibrationData& data, CalibrateOptions* fitted) -> Status {
    for (const std::string& m : models) {
      if (Status s = ParseLensModelChoice(m, data.num_cameras(), fitted); !s.ok()) return s;
    }
    for (const std::string& f : fixes) {
      if (Status s = ParseFixedInterior(f, data.num_cameras(), fitted); !s.ok()) return s;
    }
    return OkStatus();
  };
  chain->keep_undetermined = flags.keep_undetermined;
  chain->holdout_share = flags.holdout_share;
  chain->result_path = flags.out_path;
  chain->report_path = flags.report_path;
  chain->report = flags.report_options;
}

int RunChain(const CalibrateFlags& flags, CalibrationChainOptions chain, ImagePointSource& source,
             std::unordered_map<uint16_t, ControlPoint> control, Io io) {
  // What explains a failure comes before it.
  chain.on_failure_warnings = [&io](const std::vector<std::string>& warnings) {
    for (const std::string& w : warnings) io.err << "rigcal calibrate: warning: " << w << '\n';
  };
  Progress progress(io.out, "rigcal calibrate", IsTerminal(io.out));
  chain.on_step = [&progress](std::string_view step) { progress.Step(step); };
  const auto run = RunCalibrationChain(chain, source, std::move(control));
  progress.Finish();
  if (!run.ok()) {
    io.err << "rigcal calibrate: " << run.error() << '\n';
    return run.error_code() == kErrorInvalidOptions ? kExitUsage : kExitFailed;
  }
  for (const std::string& warning : run->export_warnings) {
    io.err << "rigcal calibrate: warning: export " << warning << '\n';
  }
  io.out << run->summary << "result written to " << flags.out_path << '\n';
  if (!flags.report_path.empty()) io.out << "report written to " << flags.report_path << '\n';
  if (!run->passed()) {
    std::string failing;
    for (const Verdict& v : run->verdicts) {
      if (!v.pass && v.subject != "rig") failing += (failing.empty() ? "" : ", ") + v.subject;
    }
    io.err << "rigcal calibrate: the verdict is FAIL"
           << (failing.empty() ? std::string() : " (" + failing + ")")
           << (flags.strict ? "" : "; --strict makes this exit 1") << '\n';
    if (flags.strict) return kExitFailed;
  }
  return kExitOk;
}

}  // namespace

int RunCalibrateCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Calibrates a multi-camera rig from epoch sessions (one batch each): method B (rig, with "
      "implicit constraints) or method A (single cameras). Image points come from the detections "
      "stored in epoch.json, or the images are decoded on the fly as by rigcal decode; a planar "
      "chessboard is found with OpenCV.",
      "calibrate");
  CalibrateFlags flags;
  flags.AddOptions(app);
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  CalibrationChainOptions chain;
  if (const int r = CheckCalibrateFlags(flags, io, &chain); r != kExitOk) return r;

  const ImageLimits limits{flags.max_image_pixels};
  std::unordered_map<uint16_t, ControlPoint> control;
  std::unique_ptr<ImagePointSource> source;
  const int read = !flags.target.empty()
                       ? BoardControlAndSource(flags, limits, io, &chain, &control, &source)
                       : FieldControlAndSource(flags, limits, io, &chain, &control, &source);
  if (read != kExitOk) return read;
  chain.ingest.image_limits = limits;
  if (const int r = AddSessions(flags, io, &chain.ingest); r != kExitOk) return r;
  if (flags.pixel_size > 0.0) chain.ingest.pixel_size_mm = flags.pixel_size;
  SetChainOptions(flags, &chain);
  if (!flags.compare_models.empty()) {
    auto models = ParseLensModelList(flags.compare_models);
    if (!models.ok()) {
      io.err << "rigcal calibrate: " << models.error() << '\n';
      return kExitUsage;
    }
    chain.compare_models = std::move(*models);
  }
  return RunChain(flags, chain, *source, std::move(control), io);
}

}  // namespace rigcal::cli
