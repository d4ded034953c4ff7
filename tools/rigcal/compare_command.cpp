// SPDX-License-Identifier: Apache-2.0
// rigcal compare: a result against the truth of a simulation.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <ostream>

#include "calib/field/field.h"
#include "calib/result/result.h"
#include "calib/result/truth_comparison.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/option_checks.h"
#include "util/atomic_file.h"

namespace rigcal::cli {

Expected<std::string> CompareResultWithTruthFile(const std::filesystem::path& result_path,
                                                 const std::filesystem::path& truth_path,
                                                 double max_z, bool* beyond) {
  const auto result = ReadCalibrationResult(result_path);
  if (!result.ok()) return result.failure();
  const auto text = ReadFile(truth_path);
  if (!text.ok()) return text.failure();
  const auto truth = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (truth.is_discarded()) return MakeError(truth_path.string() + ": is not JSON");
  const auto comparison = CompareWithTruth(*result, truth, truth_path.string());
  if (!comparison.ok()) return comparison.failure();
  const ParameterError* worst = comparison->Largest();
  if (beyond) *beyond = max_z > 0.0 && worst && std::abs(worst->z()) > max_z;
  std::string out = FormatTruthComparison(*comparison);
  // A self-calibrated field against where the simulator hung its markers.
  const auto truth_file = truth.find("field") != truth.end() && truth["field"].is_object()
                              ? truth["field"].value("truth_file", std::string())
                              : std::string();
  if (result->extra.contains("field") && !truth_file.empty()) {
    const std::filesystem::path path = truth_path.parent_path() / truth_file;
    const auto field = ReadFieldFile(path);
    if (!field.ok()) return field.failure();
    std::map<uint16_t, Eigen::Vector3d> positions;
    for (const FieldMarker& m : field->markers) {
      if (m.position) positions[m.code] = *m.position;
    }
    const auto field_comparison = CompareResultField(*result, positions, result_path.string());
    if (!field_comparison.ok()) return field_comparison.failure();
    if (*field_comparison) out += FormatFieldComparison(**field_comparison);
  }
  return out;
}

int RunCompareCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Compares a calibration result with the truth of a simulation (truth.json of rigcal "
      "simulate or rigcal demo): every adjusted parameter's error against its sigma, and how "
      "many lie within 1, 2 and 3 sigma. A self-calibrated field (an unsurveyed room) is "
      "compared too: its points against where the markers hang, after a similarity.",
      "compare");
  std::string result_path, truth_path;
  double max_z = 0.0;
  app.add_option("RESULT", result_path, "result.json of rigcal calibrate")->required();
  app.add_option("TRUTH", truth_path, "truth.json of rigcal simulate or rigcal demo")->required();
  app.add_option("--max-z", max_z,
                 "exit with status 1 when an error exceeds this many sigma (default 0: never)")
      ->check(AtLeast(0));
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  bool beyond = false;
  const auto text = CompareResultWithTruthFile(result_path, truth_path, max_z, &beyond);
  if (!text.ok()) {
    io.err << "rigcal compare: " << text.error() << '\n';
    return kExitFailed;
  }
  io.out << *text;
  if (beyond) {
    io.err << fmt::format("rigcal compare: an error exceeds {} sigma\n", max_z);
    return kExitFailed;
  }
  return kExitOk;
}

}  // namespace rigcal::cli
