// SPDX-License-Identifier: Apache-2.0
// `rigcal cameras` (list cameras, their formats and controls; set controls)
// and `rigcal grab` (stream epochs from all cameras, report rates, drops,
// faults and the spread of each epoch). Field capture with marker decoding
// is `rigcal capture`; these two only talk to cameras.

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>
#include <ostream>

#include "capture/backends/backends.h"
#include "capture/discovery.h"
#include "capture/grabber.h"
#include "capture/luma.h"
#include "capture/mock/mock_v4l2.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/option_checks.h"
#include "util/log.h"

namespace rigcal::cli {
namespace {

using namespace rigcal::capture;

struct DeviceSelection {
  std::string dev_root = "/dev";
  std::string sys_root = "/sys";
  std::vector<std::string> cameras;  // ids or node paths; empty: all
  int mock = 0;                      // > 0: that many mock cameras, no kernel
  std::string backend = "v4l2";

  void AddOptions(CLI::App& app) {
    app.add_option("--backend", backend, "v4l2, or libcamera when rigcal was built with it")
        ->check(CLI::IsMember({"v4l2", "libcamera"}))
        ->capture_default_str();
    app.add_option("--dev-root", dev_root, "where the device nodes are")->capture_default_str();
    app.add_option("--sys-root", sys_root, "where sysfs is")->capture_default_str();
    app.add_option("--camera", cameras, "camera id or device node (repeatable; default: all)");
    app.add_option("--mock", mock,
                   "use N mock cameras (test patterns, real time) instead of V4L2 (default 0: "
                   "the real cameras)")
        ->check(CLI::Range(0, 64));
  }
};

// The seam and the cameras a command works on.
struct Rig {
  std::unique_ptr<MockV4l2Io> mock;
  V4l2Io* io = nullptr;
  DiscoveryOptions discovery;
  std::vector<DiscoveredCamera> cameras;
};

Rig OpenRig(const DeviceSelection& sel) {
  Rig rig;
  rig.discovery = {sel.dev_root, sel.sys_root};
  if (sel.mock > 0) {
    rig.mock = std::make_unique<MockV4l2Io>(std::make_shared<TestPatternGenerator>(),
                                            MockV4l2Io::Clock::kRealTime);
    for (int i = 0; i < sel.mock; ++i) {
      MockCameraSpec spec;
      spec.phase_ns = 33'333'333LL * i / sel.mock;
      spec.bus_info = fmt::format("usb-mock-{}", i + 1);
      const std::string path = fmt::format("mock:/dev/video{}", 2 * i);
      rig.mock->AddCamera(path, spec);
      rig.cameras.push_back({fmt::format("mock-usb-0:{}:1.0-video-index0", i + 1), path,
                             "Mock Webcam", "rigcal-mock", spec.bus_info});
    }
    rig.io = rig.mock.get();
  } else {
    rig.io = &KernelIo();
    rig.cameras = DiscoverCameras(*rig.io, rig.discovery);
  }
  if (!sel.cameras.empty()) {
    std::vector<DiscoveredCamera> chosen;
    for (const std::string& want : sel.cameras) {
      for (const DiscoveredCamera& c : rig.cameras) {
        if (c.id == want || c.path == want) chosen.push_back(c);
      }
    }
    rig.cameras = std::move(chosen);
  }
  return rig;
}

// The line saying no camera was found, and lines with the likely causes
// seen on the machine: no device node, nodes the user may not open, nodes
// that are no capture devices.
std::string NoCameraMessage(const DeviceSelection& sel) {
  if (!sel.cameras.empty())
    return "rigcal: none of the cameras asked for is there (see 'rigcal cameras')";
  std::string message = fmt::format(
      "rigcal: no V4L2 video capture camera found under {} (sysfs {})", sel.dev_root, sel.sys_root);
  std::vector<std::string> nodes, denied;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(sel.dev_root, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("video", 0) != 0) continue;
    nodes.push_back(entry.path().string());
    const int fd = ::open(entry.path().c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd >= 0) {
      ::close(fd);
    } else if (errno == EACCES || errno == EPERM) {
      denied.push_back(entry.path().string());
    }
  }
  std::sort(nodes.begin(), nodes.end());
  std::sort(denied.begin(), denied.end());
  auto join = [](const std::vector<std::string>& list) {
    std::string out;
    for (size_t i = 0; i < list.size() && i < 4; ++i) out += (i ? ", " : "") + list[i];
    if (list.size() > 4) out += fmt::format(" and {} more", list.size() - 4);
    return out;
  };
  if (nodes.empty()) {
    message += fmt::format(
        "\n  no {}/video* device node: is a webcam plugged in (lsusb) and its driver loaded "
        "(uvcvideo; dmesg)?",
        sel.dev_root);
  } else if (!denied.empty()) {
    message += fmt::format(
        "\n  {}: permission denied: add the user to group 'video' (sudo usermod -aG video "
        "$USER, then log in again) or run as root",
        join(denied));
  } else {
    message += fmt::format(
        "\n  {} open but none offers video capture (metadata or output nodes; 'v4l2-ctl "
        "--list-devices' tells them apart)",
        join(nodes));
  }
  message +=
      "\n  without cameras: 'rigcal cameras --mock 4' and 'rigcal grab --mock 4' use mock "
      "cameras, 'rigcal capture --virtual' and 'rigcal demo' a virtual rig";
  return message;
}

std::string Normalised(const std::string& name) {
  std::string out;
  for (char ch : name) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (std::isalnum(c)) {
      out += static_cast<char>(std::tolower(c));
    } else if (!out.empty() && out.back() != '_') {
      out += '_';
    }
  }
  while (!out.empty() && out.back() == '_') out.pop_back();
  return out;
}

// "Gain", "gain", "exposure_time_absolute" or "0x00980913" -> the control's id; 0 if none.
uint32_t FindControl(V4l2Device& device, const std::string& name) {
  if (name.rfind("0x", 0) == 0)
    return static_cast<uint32_t>(std::strtoul(name.c_str(), nullptr, 16));
  std::vector<ControlInfo> controls;
  if (device.EnumerateControls(&controls) < 0) return 0;
  for (const ControlInfo& c : controls) {
    if (Normalised(c.name) == Normalised(name)) return c.id;
  }
  return 0;
}

std::string FpsText(Fraction f) {
  if (!f.numerator) return "?";
  return fmt::format("{:g}", static_cast<double>(f.denominator) / f.numerator);
}

void PrintFormats(V4l2Device& device, std::ostream& out) {
  std::vector<FormatDescription> formats;
  device.EnumerateFormats(&formats);
  for (const FormatDescription& f : formats) {
    std::vector<FrameSize> sizes;
    device.EnumerateFrameSizes(f.pixel_format, &sizes);
    for (const FrameSize& s : sizes) {
      std::vector<Fraction> intervals;
      device.EnumerateFrameIntervals(f.pixel_format, s, &intervals);
      std::string rates;
      for (const Fraction& i : intervals) rates += (rates.empty() ? "" : " ") + FpsText(i);
      out << fmt::format("    {} {}x{}: {} fps\n", FourCcToString(f.pixel_format), s.width,
                         s.height, rates.empty() ? "?" : rates);
    }
  }
}

void PrintControls(V4l2Device& device, std::ostream& out) {
  std::vector<ControlInfo> controls;
  device.EnumerateControls(&controls);
  for (const ControlInfo& c : controls) {
    int32_t value = 0;
    const int r = device.GetControl(c.id, &value);
    std::string line = fmt::format("    0x{:08x} {} = {}", c.id, c.name,
                                   r == 0 ? std::to_string(value) : std::string("(write-only)"));
    line += fmt::format(" [{}..{}", c.minimum, c.maximum);
    if (c.step > 1) line += fmt::format(" step {}", c.step);
    line += fmt::format(", default {}]", c.default_value);
    if (!c.menu.empty()) {
      std::string items;
      for (const auto& [index, name] : c.menu)
        items += fmt::format("{}{}={}", items.empty() ? "" : ", ", index, name);
      line += " {" + items + "}";
    }
    if (c.flags & V4L2_CTRL_FLAG_INACTIVE) line += " inactive";
    if (c.flags & V4L2_CTRL_FLAG_READ_ONLY) line += " read-only";
    out << line << '\n';
  }
}

int ListLibcamera(Io io) {
  const auto cameras = ListLibcameraBackendCameras();
  if (!cameras.ok()) {
    io.err << "rigcal: " << cameras.error() << '\n';
    return kExitFailed;
  }
  if (cameras->empty()) {
    io.err << "rigcal: libcamera: no camera found\n";
    return kExitFailed;
  }
  for (const LibcameraCamera& c : *cameras) {
    io.out << c.id << "  " << (c.model.empty() ? "(no model)" : c.model) << " (libcamera)\n";
  }
  return kExitOk;
}

// The options of `rigcal grab` beyond the device selection.
struct GrabFlags {
  int epochs = 100;
  std::string format = "MJPG", size = "1920x1080";
  double fps = 30, tolerance_ms = 0, timeout_s = 5, reopen_ms = 1000;
  uint32_t buffers = 4;
  bool decode = false;
  std::optional<int32_t> exposure, focus, white_balance, power_line, gain;
  std::string log_level = "info";

  void AddOptions(CLI::App& app) {
    app.add_option("--epochs", epochs, "epochs to grab")
        ->check(Within(1, 1e9))
        ->capture_default_str();
    app.add_option("--format", format, "pixel format (MJPG, YUYV, GREY, RGB3, BGR3)")
        ->capture_default_str();
    app.add_option("--size", size, "frame size WxH")->capture_default_str();
    app.add_option("--fps", fps, "frame rate")->check(Above(0, 1000))->capture_default_str();
    app.add_option("--buffers", buffers, "MMAP buffers per camera")
        ->check(CLI::Range(4, 32))
        ->capture_default_str();
    app.add_option("--tolerance-ms", tolerance_ms,
                   "epoch tolerance (default: half a frame period)");
    app.add_option("--timeout-s", timeout_s, "longest wait for one epoch")
        ->check(Above(0, 86400))
        ->capture_default_str();
    app.add_option("--reopen-ms", reopen_ms, "how often a lost camera is looked for")
        ->check(Above(0, 3.6e6))
        ->capture_default_str();
    app.add_flag("--decode", decode, "decode every frame to luma and count the frames that fail");
    app.add_option("--exposure", exposure,
                   "manual exposure, 100 us units (default: the camera's automatic)");
    app.add_option("--focus", focus,
                   "manual focus, driver units (default: the camera's automatic)");
    app.add_option("--white-balance", white_balance,
                   "manual white balance, kelvin (default: the camera's automatic)");
    app.add_option("--power-line", power_line,
                   "power line frequency: 0 off, 1 50 Hz, 2 60 Hz (default: as set)");
    app.add_option("--gain", gain, "manual gain, driver units (default: as set)");
    app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")
        ->capture_default_str();
  }
};

// What the flags ask of every camera.
struct GrabSettings {
  FourCc pixel_format = 0;
  unsigned width = 0, height = 0;
  CameraControls controls;
};

// The log level set and the flags checked: kExitOk, or kExitUsage with the
// message written.
int ApplyGrabFlags(const GrabFlags& flags, Io io, GrabSettings* settings) {
  settings->controls.exposure_auto_priority_off = true;
  if (!SetLogLevel(flags.log_level)) {
    io.err << "rigcal grab: unknown log level '" << flags.log_level << "'\n";
    return kExitUsage;
  }
  settings->pixel_format = FourCcFromString(flags.format);
  if (settings->pixel_format == 0 ||
      std::sscanf(flags.size.c_str(), "%ux%u", &settings->width, &settings->height) != 2 ||
      !settings->width || !settings->height) {
    io.err << "rigcal grab: --format wants four characters and --size WxH\n";
    return kExitUsage;
  }
  settings->controls.exposure_100us = flags.exposure;
  settings->controls.focus = flags.focus;
  settings->controls.white_balance_kelvin = flags.white_balance;
  settings->controls.power_line_frequency = flags.power_line;
  settings->controls.gain = flags.gain;
  return kExitOk;
}

CameraConfig MakeCameraConfig(const GrabFlags& flags, const GrabSettings& settings,
                              const std::string& id, const std::string& path) {
  CameraConfig config;
  config.id = id;
  config.path = path;
  config.pixel_format = settings.pixel_format;
  config.width = settings.width;
  config.height = settings.height;
  config.interval = flags.fps == static_cast<double>(int(flags.fps))
                        ? Fraction{1, static_cast<uint32_t>(flags.fps)}
                        : Fraction{1000, static_cast<uint32_t>(flags.fps * 1000 + 0.5)};
  config.buffers = flags.buffers;
  config.controls = settings.controls;
  return config;
}

// The libcamera grabber of the cameras asked for (default: all libcamera
// lists): kExitOk, or kExitFailed with the message written.
int MakeLibcameraGrabberOf(const DeviceSelection& sel, const GrabFlags& flags,
                           const GrabSettings& settings, const GrabberOptions& options, Io io,
                           std::vector<CameraConfig>* configs,
                           std::unique_ptr<MultiCamera>* grabber) {
  std::vector<std::string> ids = sel.cameras;
  if (ids.empty()) {
    const auto found = ListLibcameraBackendCameras();
    if (!found.ok()) {
      io.err << "rigcal grab: " << found.error() << '\n';
      return kExitFailed;
    }
    for (const LibcameraCamera& c : *found) ids.push_back(c.id);
  }
  if (ids.empty()) {
    io.err << "rigcal grab: libcamera: no camera found\n";
    return kExitFailed;
  }
  for (const std::string& id : ids) configs->push_back(MakeCameraConfig(flags, settings, id, ""));
  auto made = MakeLibcameraGrabber(*configs, options);
  if (!made.ok()) {
    io.err << "rigcal grab: " << made.error() << '\n';
    return kExitFailed;
  }
  *grabber = std::move(*made);
  return kExitOk;
}

// The V4L2 grabber of the selected cameras, which uses *rig's seam (*rig
// must outlive it): kExitOk, or kExitFailed with the message written.
int MakeV4l2GrabberOf(const DeviceSelection& sel, const GrabFlags& flags,
                      const GrabSettings& settings, GrabberOptions options, Io io, Rig* rig,
                      std::vector<CameraConfig>* configs, std::unique_ptr<MultiCamera>* grabber) {
  *rig = OpenRig(sel);
  if (rig->cameras.empty()) {
    io.err << NoCameraMessage(sel) << '\n';
    return kExitFailed;
  }
  for (const DiscoveredCamera& c : rig->cameras)
    configs->push_back(MakeCameraConfig(flags, settings, c.id, c.path));
  if (rig->mock) {
    std::map<std::string, std::string> mock_paths;
    for (const auto& c : rig->cameras) mock_paths[c.id] = c.path;
    options.resolve_path = [mock_paths](const std::string& id) { return mock_paths.at(id); };
  } else {
    options.resolve_path = [io_ptr = rig->io, discovery = rig->discovery](const std::string& id) {
      return FindCameraPath(*io_ptr, discovery, id);
    };
  }
  *grabber = std::make_unique<V4l2Grabber>(*rig->io, *configs, options);
  return kExitOk;
}

// What the epochs grabbed add up to.
struct GrabTally {
  std::vector<uint64_t> decode_failures;  // per camera
  int grabbed = 0, partial = 0;
  double spread_sum_ms = 0, spread_max_ms = 0;
  int64_t first_ns = 0, last_ns = 0;
};

// Grabs up to --epochs epochs (the first that does not come ends it, as a
// failure), decoding every frame with --decode.
int GrabEpochs(MultiCamera& grabber, const GrabFlags& flags,
               const std::vector<CameraConfig>& configs, Io io, GrabTally* tally) {
  GrabbedEpoch epoch;
  LumaDecoder decoder;
  LumaImage luma;
  tally->decode_failures.assign(configs.size(), 0);
  for (int i = 0; i < flags.epochs; ++i) {
    const int r = grabber.GrabEpoch(&epoch, static_cast<int64_t>(flags.timeout_s * 1e9));
    if (r < 0) {
      io.err << fmt::format("rigcal grab: epoch {}: {}\n", i,
                            r == -ENODEV
                                ? "no camera is streaming"
                                : fmt::format("no complete epoch within {} s", flags.timeout_s));
      return kExitFailed;
    }
    if (tally->grabbed == 0) tally->first_ns = epoch.reference_ns;
    tally->last_ns = epoch.reference_ns;
    ++tally->grabbed;
    tally->partial += !epoch.missing.empty();
    tally->spread_sum_ms += epoch.spread_ns / 1e6;
    tally->spread_max_ms = std::max(tally->spread_max_ms, epoch.spread_ns / 1e6);
    if (flags.decode) {
      for (const EpochFrame& f : epoch.frames) {
        if (Status s = decoder.Decode(f.format, f.data, &luma); !s.ok()) {
          ++tally->decode_failures[static_cast<size_t>(f.camera)];
          PrefixedLog(configs[static_cast<size_t>(f.camera)].id)
              ->warn("frame {}: {}", f.sequence, s.error());
        }
      }
    }
  }
  return kExitOk;
}

void PrintGrabReport(const MultiCamera& grabber, const GrabFlags& flags, const GrabTally& tally,
                     size_t cameras, Io io) {
  const int grabbed = tally.grabbed;
  const double seconds = (tally.last_ns - tally.first_ns) / 1e9;
  io.out << fmt::format(
      "grabbed {} epochs from {} cameras in {:.2f} s ({:.2f} epochs/s); {} with a camera missing; "
      "spread mean {:.2f} ms, max {:.2f} ms, tolerance {:.2f} ms\n",
      grabbed, cameras, seconds, grabbed > 1 ? (grabbed - 1) / seconds : 0.0, tally.partial,
      grabbed ? tally.spread_sum_ms / grabbed : 0.0, tally.spread_max_ms,
      grabber.tolerance_ns() / 1e6);
  const auto stats = grabber.Stats();
  for (size_t c = 0; c < stats.size(); ++c) {
    const CameraStats& s = stats[c];
    io.out << fmt::format(
        "camera {}: {} frames {:.2f} fps, dropped {}, error frames {}, io errors {}, timestamp "
        "jumps {}, stalls {}, restarts {}, lost {}, reopened {}{}{}\n",
        s.id, s.frames, s.MeasuredFps(), s.dropped, s.error_frames, s.io_errors, s.timestamp_jumps,
        s.stalls, s.stream_restarts, s.lost, s.reopened,
        flags.decode ? fmt::format(", decode failures {}", tally.decode_failures[c]) : "",
        s.streaming ? "" : ", NOT STREAMING");
  }
}

}  // namespace

int RunCamerasCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Lists the V4L2 cameras with their stable ids (from /dev/v4l/by-path), and on request their "
      "formats, frame sizes and rates and their controls; sets controls by name or ID and reads "
      "them back.",
      "cameras");
  DeviceSelection sel;
  sel.AddOptions(app);
  bool formats = false, controls = false;
  std::vector<std::string> sets;
  app.add_flag("--formats", formats, "list formats, frame sizes and frame rates");
  app.add_flag("--controls", controls, "list controls with their values and ranges");
  app.add_option("--set", sets,
                 "set a control, NAME=VALUE or 0xID=VALUE (repeatable; default: none)");
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  if (sel.backend == "libcamera") return ListLibcamera(io);

  Rig rig = OpenRig(sel);
  if (rig.cameras.empty()) {
    io.err << NoCameraMessage(sel) << '\n';
    return kExitFailed;
  }
  bool failed = false;
  for (const DiscoveredCamera& c : rig.cameras) {
    io.out << fmt::format("{}  {}  {} ({}, {})\n", c.id, c.path, c.card, c.driver, c.bus_info);
    if (!formats && !controls && sets.empty()) continue;
    V4l2Device device(*rig.io);
    if (const int r = device.Open(c.path); r < 0) {
      io.err << fmt::format("rigcal: {}: cannot open {}: {}\n", c.id, c.path, std::strerror(-r));
      failed = true;
      continue;
    }
    for (const std::string& set : sets) {
      const size_t eq = set.find('=');
      if (eq == std::string::npos || eq == 0) {
        io.err << "rigcal cameras: --set wants NAME=VALUE, not '" << set << "'\n";
        return kExitUsage;
      }
      const std::string name = set.substr(0, eq);
      const uint32_t id = FindControl(device, name);
      ControlInfo info;
      if (id == 0 || device.QueryControl(id, &info) < 0) {
        io.err << fmt::format("rigcal: {}: no control '{}'\n", c.id, name);
        failed = true;
        continue;
      }
      int32_t value = static_cast<int32_t>(std::strtol(set.c_str() + eq + 1, nullptr, 0));
      const int32_t requested = value;
      if (const int r = device.SetControl(id, &value); r < 0) {
        io.err << fmt::format("rigcal: {}: setting {} to {}: {}\n", c.id, info.name, requested,
                              std::strerror(-r));
        failed = true;
        continue;
      }
      io.out << fmt::format("  set {} = {}{}\n", info.name, value,
                            value == requested ? "" : fmt::format(" (asked {})", requested));
    }
    if (formats) PrintFormats(device, io.out);
    if (controls) PrintControls(device, io.out);
  }
  return failed ? kExitFailed : kExitOk;
}

int RunGrabCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Streams from all cameras at once and groups their frames into epochs (one frame per "
      "camera, timestamps within a tolerance of a common time); reports per camera the rate, "
      "drops, error frames, I/O errors, timestamp jumps, losses and re-opens, and the epochs' "
      "spread. Cameras that fail are re-opened while the others stream.",
      "grab");
  DeviceSelection sel;
  sel.AddOptions(app);
  GrabFlags flags;
  flags.AddOptions(app);
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  GrabSettings settings;
  if (const int r = ApplyGrabFlags(flags, io, &settings); r != kExitOk) return r;

  GrabberOptions options;
  options.tolerance_ns = static_cast<int64_t>(flags.tolerance_ms * 1e6);
  options.reopen_interval_ns = static_cast<int64_t>(flags.reopen_ms * 1e6);
  std::vector<CameraConfig> configs;
  Rig rig;  // outlives the grabber, which uses its seam
  std::unique_ptr<MultiCamera> grabber;
  const int made =
      sel.backend == "libcamera"
          ? MakeLibcameraGrabberOf(sel, flags, settings, options, io, &configs, &grabber)
          : MakeV4l2GrabberOf(sel, flags, settings, options, io, &rig, &configs, &grabber);
  if (made != kExitOk) return made;
  if (Status s = grabber->Start(); !s.ok()) {
    io.err << "rigcal grab: " << s.error() << '\n';
    return kExitFailed;
  }

  GrabTally tally;
  const int result = GrabEpochs(*grabber, flags, configs, io, &tally);
  PrintGrabReport(*grabber, flags, tally, configs.size(), io);
  return result;
}

}  // namespace rigcal::cli
