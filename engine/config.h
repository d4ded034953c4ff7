// SPDX-License-Identifier: Apache-2.0
#pragma once
// rigcald's configuration file.
//
// An INI file, read with inih: `key = value` lines under `[daemon]` and one
// `[camera N]` section per camera (N = the camera's index in the rig,
// 0-based). Comments: a line starting with `#` or `;`, and after a value a
// `#` or `;` that follows whitespace, to the end of the line. A `#` or `;`
// inside a value is part of it (`output = /data/run#1;a` is that path); a
// value that must hold ` #`, ` ;` or leading/trailing blanks is written in
// double quotes, `output = "/data/run #1"`, with `\"` and `\\` inside. A line
// holds at most 198 characters. Example:
//
//   [daemon]
//   field = /etc/rigcal/field.csv
//   output = /var/lib/rigcal/sessions
//   calibration = /var/lib/rigcal/calibration
//   socket = /run/rigcal/control.sock
//   trigger = still            # manual | interval | still
//   interval_s = 5             # trigger = interval
//   still_s = 1.5              # trigger = still: how long every camera must see a still scene
//   calibrate_after = 40       # epochs; 0 = only on request
//   max_pending_epochs = 2     # epochs decoding at once; a trigger beyond is skipped
//   pixel_size_mm = 0.0025
//
//   [camera 0]
//   id = pci-0000:00:14.0-usb-0:1.1:1.0   # /dev/v4l/by-path name, or a device path
//   format = MJPG                         # MJPG | YUYV | GREY
//   width = 1920
//   height = 1080
//   fps = 30
//   exposure_us = 8000                    # manual exposure; absent = the camera's auto
//
// An optional [calibration] section names the exports (docs/formats.md,
// "Exports") the on-board calibrator writes beside each new result.json:
//
//   [calibration]
//   exports = opencv, kalibr   # any of opencv, ros, kalibr, colmap, mrcal; empty = none
//   model = kannala-brandt, 3:double-sphere   # lens models as `rigcal calibrate --model`
//                                             # (all cameras, or N:model); default fraser
//
// Instead of [camera N] sections, a [virtual] section runs the daemon on the
// embedded virtual rig (mock V4L2 webcams serving renders of the simulated
// field; engine/virtual_rig); the generated field is written to `field`:
//
//   [virtual]
//   cameras = 8
//   width = 1920          # pixel pitch scales so the field of view stays ~60°
//   height = 1080
//   poses = 12            # the rig moves on to the next pose after each epoch
//   seed = 1
//
// Errors read "<file>:<line>: <what>", or "<file>: <what>" for what is missing.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calib/export/export.h"
#include "engine/live_status.h"
#include "util/expected.h"

namespace rigcal::engine {

enum class TriggerMode { kManual, kInterval, kStill };

// One [camera N] section of rigcald.conf (capture::CameraConfig is what the
// grabber opens from it: camera_setup.h).
struct CameraSettings {
  int index = 0;
  std::string id;  // stable id (by-path name) or a device path
  std::string pixel_format = "MJPG";
  int width = 1920;
  int height = 1080;
  double fps = 30.0;
  std::optional<int> exposure_us;  // manual exposure time
  std::optional<int> gain;
  std::optional<int> focus;  // manual focus (absolute), autofocus off
  std::optional<int> white_balance_k;
  std::optional<int> power_line_hz;     // 0 (off), 50 or 60
  std::optional<double> pixel_size_mm;  // overrides [daemon] pixel_size_mm
};

struct VirtualRigConfig {
  int cameras = 8;
  int width = 1920;
  int height = 1080;
  int poses = 12;
  uint64_t seed = 1;
};

struct DaemonConfig {
  std::filesystem::path field;
  std::filesystem::path output = "/var/lib/rigcal/sessions";
  std::filesystem::path calibration = "/var/lib/rigcal/calibration";
  std::filesystem::path socket = "/run/rigcal/control.sock";
  TriggerMode trigger = TriggerMode::kManual;
  double interval_s = 5.0;
  double still_s = 1.5;
  int calibrate_after = 0;
  int workers = 0;  // decoding threads; 0 = one per core
  // Epochs captured and still being decoded or stored, at most; a trigger
  // while this many are in flight is skipped (and counted), never queued.
  int max_pending_epochs = 2;
  int master = 0;
  double pixel_size_mm = 0.0;                   // 0 = unknown (image-plane units are pixels)
  double sync_tolerance_ms = 0.0;               // 0 = half a frame period
  std::vector<CameraSettings> cameras;          // sorted by index, indices 0..m-1
  std::optional<VirtualRigConfig> virtual_rig;  // [virtual]: cameras is empty
  // [calibration] exports: written beside each new result.json, in order.
  std::vector<ExportFormat> exports;
  // [calibration] model: each a `rigcal calibrate --model` choice, in order
  // (calib/adjust/camera_options.h); the names checked here, the camera
  // numbers against the cameras calibrated.
  std::vector<std::string> lens_models;
  // [calibration] survey_out: with an unsurveyed field (plane rows), the
  // field as the self-calibration found it is written there after each
  // calibration (docs/unsurveyed-fields.md); empty: not written.
  std::filesystem::path survey_out;
  // Previews and verdicts: preview_hz, enough_epochs, enough_coverage,
  // judge_precision (true | false), max_projection_sigma_px,
  // uncertainty_distance_mm.
  LiveOptions live;
};

Expected<DaemonConfig> ParseDaemonConfig(const std::string& text, const std::string& source);
Expected<DaemonConfig> ReadDaemonConfig(const std::filesystem::path& path);

std::string_view TriggerModeName(TriggerMode mode);

}  // namespace rigcal::engine
