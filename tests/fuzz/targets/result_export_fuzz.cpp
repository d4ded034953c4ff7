// SPDX-License-Identifier: Apache-2.0
// result.json on to the exports (rigcal export, and calibrate --export): a
// result the reader takes is exported in every format, or refused in one
// line; nothing else (issue 29: export wrote camera_-1 for a result with a
// negative index).

#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/export/export.h"
#include "calib/result/result.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json root = nlohmann::json::parse(data, data + size, nullptr,
                                                    /*allow_exceptions=*/false);
  if (root.is_discarded()) return 0;
  const auto result = rigcal::CalibrationResultFromJson(root, "fuzz.json");
  if (!result.ok()) return 0;
  // Keep each run short: the exports fit every camera.
  if (result->cameras.size() > 16) return 0;
  for (const rigcal::ExportFormat format :
       {rigcal::ExportFormat::kOpenCv, rigcal::ExportFormat::kRos, rigcal::ExportFormat::kKalibr,
        rigcal::ExportFormat::kColmap, rigcal::ExportFormat::kMrcal}) {
    const auto prepared = rigcal::PrepareExports(*result, {format});
    if (!prepared.ok()) {
      if (prepared.error().find('\n') != std::string::npos) std::abort();
      continue;
    }
    for (const rigcal::PreparedExport& e : *prepared) {
      for (const rigcal::ExportFile& f : e.files) {
        // A file name from the data is one of ours: no "camera_-1", no path.
        if (f.name.find('/') != std::string::npos || f.name.find("_-") != std::string::npos)
          std::abort();
      }
    }
  }
  return 0;
}
