// SPDX-License-Identifier: Apache-2.0
#pragma once
// The report's command-line options, shared by `rigcal report` and the
// commands that end a calibration (`calibrate --report`, `capture
// --calibrate`).

#include "calib/report/report.h"

namespace CLI {
class App;
}

namespace rigcal::cli {

// --max-sigma0-px, --max-rms-px, --max-check-rms-mm, --min-coverage,
// --uncertainty-distance-mm, with the defaults of report.h.
void AddReportOptions(CLI::App& app, ReportOptions* options);

}  // namespace rigcal::cli
