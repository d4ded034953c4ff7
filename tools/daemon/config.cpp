#include "tools/daemon/config.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "util/atomic_file.h"

namespace rigcal::daemon {
namespace {

std::string Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

// A value with its trailing comment removed.
std::string StripComment(std::string_view value) {
  const auto pos = value.find_first_of("#;");
  return Trim(pos == std::string_view::npos ? value : value.substr(0, pos));
}

class ConfigParser {
 public:
  explicit ConfigParser(std::string source) : source_(std::move(source)) {}

  Expected<DaemonConfig> Parse(const std::string& text) {
    std::istringstream in(text);
    std::string raw;
    int line = 0;
    enum class Section { kNone, kDaemon, kCamera, kVirtual, kCalibration } section = Section::kNone;
    CameraConfig* camera = nullptr;
    std::set<std::string> seen_keys;
    std::map<int, int> camera_line;
    while (std::getline(in, raw)) {
      ++line;
      const std::string s = Trim(raw);
      if (s.empty() || s[0] == '#' || s[0] == ';') continue;
      if (s.front() == '[') {
        if (s.back() != ']') return Fail(line, "section header lacks ']'");
        const std::string name = Trim(std::string_view(s).substr(1, s.size() - 2));
        seen_keys.clear();
        if (name == "daemon") {
          if (saw_daemon_) return Fail(line, "second [daemon] section");
          saw_daemon_ = true;
          section = Section::kDaemon;
          continue;
        }
        if (name == "virtual") {
          if (config_.virtual_rig) return Fail(line, "second [virtual] section");
          config_.virtual_rig = VirtualRigConfig{};
          section = Section::kVirtual;
          continue;
        }
        if (name == "calibration") {
          if (saw_calibration_) return Fail(line, "second [calibration] section");
          saw_calibration_ = true;
          section = Section::kCalibration;
          continue;
        }
        int index = -1;
        if (name.rfind("camera ", 0) == 0) {
          const std::string n = Trim(std::string_view(name).substr(7));
          const auto [p, ec] = std::from_chars(n.data(), n.data() + n.size(), index);
          if (ec != std::errc() || p != n.data() + n.size()) index = -1;
        }
        if (index < 0 || index > 255) {
          return Fail(line, fmt::format("unknown section [{}] (expected [daemon], [camera N], "
                                        "[virtual] or [calibration])",
                                        name));
        }
        if (camera_line.count(index)) {
          return Fail(line, fmt::format("[camera {}] repeats the section of line {}", index,
                                        camera_line[index]));
        }
        camera_line[index] = line;
        config_.cameras.push_back(CameraConfig{});
        camera = &config_.cameras.back();
        camera->index = index;
        section = Section::kCamera;
        continue;
      }
      const auto eq = s.find('=');
      if (eq == std::string::npos) return Fail(line, fmt::format("'{}' is not key = value", s));
      const std::string key = Trim(std::string_view(s).substr(0, eq));
      const std::string value = StripComment(std::string_view(s).substr(eq + 1));
      if (section == Section::kNone) return Fail(line, "key before any [section]");
      if (!seen_keys.insert(key).second) return Fail(line, fmt::format("'{}' given twice", key));
      const Status st = section == Section::kDaemon        ? DaemonKey(line, key, value)
                        : section == Section::kVirtual     ? VirtualKey(line, key, value)
                        : section == Section::kCalibration ? CalibrationKey(line, key, value)
                                                           : CameraKey(line, key, value, camera);
      if (!st.ok()) return MakeError(st.error());
    }
    return Finish();
  }

 private:
  Error Fail(int line, const std::string& what) const {
    return MakeError(fmt::format("{}:{}: {}", source_, line, what));
  }

  Expected<double> Number(int line, const std::string& key, const std::string& value, double lo,
                          double hi) const {
    double v = 0;
    const auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
    if (value.empty() || ec != std::errc() || p != value.data() + value.size() ||
        !std::isfinite(v)) {
      return Fail(line, fmt::format("{} '{}' is not a number", key, value));
    }
    if (v < lo || v > hi)
      return Fail(line, fmt::format("{} {} is outside {}-{}", key, value, lo, hi));
    return v;
  }

  Expected<int> Integer(int line, const std::string& key, const std::string& value, int lo,
                        int hi) const {
    int v = 0;
    const auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
    if (value.empty() || ec != std::errc() || p != value.data() + value.size()) {
      return Fail(line, fmt::format("{} '{}' is not an integer", key, value));
    }
    if (v < lo || v > hi)
      return Fail(line, fmt::format("{} {} is outside {}-{}", key, value, lo, hi));
    return v;
  }

  template <typename T, typename Target>
  Status Assign(Expected<T> parsed, Target* target) {
    if (!parsed.ok()) return MakeError(parsed.error());
    *target = *parsed;
    return OkStatus();
  }

  Status DaemonKey(int line, const std::string& key, const std::string& value) {
    DaemonConfig& c = config_;
    if (key == "field") return Path(line, key, value, &c.field);
    if (key == "output") return Path(line, key, value, &c.output);
    if (key == "calibration") return Path(line, key, value, &c.calibration);
    if (key == "socket") return Path(line, key, value, &c.socket);
    if (key == "trigger") {
      if (value == "manual")
        c.trigger = TriggerMode::kManual;
      else if (value == "interval")
        c.trigger = TriggerMode::kInterval;
      else if (value == "still")
        c.trigger = TriggerMode::kStill;
      else
        return Fail(line, fmt::format("trigger '{}' is not manual, interval or still", value));
      return OkStatus();
    }
    if (key == "interval_s") return Assign(Number(line, key, value, 0.01, 86400), &c.interval_s);
    if (key == "still_s") return Assign(Number(line, key, value, 0.0, 3600), &c.still_s);
    if (key == "calibrate_after")
      return Assign(Integer(line, key, value, 0, 100000), &c.calibrate_after);
    if (key == "workers") return Assign(Integer(line, key, value, 0, 256), &c.workers);
    if (key == "max_pending_epochs") {
      return Assign(Integer(line, key, value, 1, 64), &c.max_pending_epochs);
    }
    if (key == "master") return Assign(Integer(line, key, value, 0, 255), &c.master);
    if (key == "pixel_size_mm") return Assign(Number(line, key, value, 0.0, 1.0), &c.pixel_size_mm);
    if (key == "sync_tolerance_ms") {
      return Assign(Number(line, key, value, 0.0, 10000), &c.sync_tolerance_ms);
    }
    if (key == "preview_hz") return Assign(Number(line, key, value, 0.0, 30.0), &c.live.preview_hz);
    if (key == "enough_epochs") {
      return Assign(Integer(line, key, value, 1, 100000), &c.live.enough_epochs);
    }
    if (key == "enough_coverage") {
      return Assign(Number(line, key, value, 0.0, 1.0), &c.live.enough_coverage);
    }
    return Fail(line, fmt::format("unknown key '{}' in [daemon]", key));
  }

  Status CameraKey(int line, const std::string& key, const std::string& value, CameraConfig* cam) {
    if (key == "id") {
      if (value.empty()) return Fail(line, "id is empty");
      cam->id = value;
      return OkStatus();
    }
    if (key == "format") {
      if (value != "MJPG" && value != "YUYV" && value != "GREY") {
        return Fail(line, fmt::format("format '{}' is not MJPG, YUYV or GREY", value));
      }
      cam->pixel_format = value;
      return OkStatus();
    }
    if (key == "width") return Assign(Integer(line, key, value, 16, 16384), &cam->width);
    if (key == "height") return Assign(Integer(line, key, value, 16, 16384), &cam->height);
    if (key == "fps") return Assign(Number(line, key, value, 0.1, 1000), &cam->fps);
    if (key == "exposure_us")
      return Assign(Integer(line, key, value, 1, 10000000), &cam->exposure_us);
    if (key == "gain") return Assign(Integer(line, key, value, 0, 100000), &cam->gain);
    if (key == "focus") return Assign(Integer(line, key, value, 0, 100000), &cam->focus);
    if (key == "white_balance_k") {
      return Assign(Integer(line, key, value, 1000, 20000), &cam->white_balance_k);
    }
    if (key == "power_line_hz") {
      const auto v = Integer(line, key, value, 0, 60);
      if (v.ok() && *v != 0 && *v != 50 && *v != 60) {
        return Fail(line, fmt::format("power_line_hz {} is not 0, 50 or 60", *v));
      }
      return Assign(v, &cam->power_line_hz);
    }
    if (key == "pixel_size_mm") {
      return Assign(Number(line, key, value, 1e-6, 1.0), &cam->pixel_size_mm);
    }
    return Fail(line, fmt::format("unknown key '{}' in [camera {}]", key, cam->index));
  }

  Status VirtualKey(int line, const std::string& key, const std::string& value) {
    VirtualRigConfig& v = *config_.virtual_rig;
    if (key == "cameras") return Assign(Integer(line, key, value, 2, 64), &v.cameras);
    if (key == "width") return Assign(Integer(line, key, value, 64, 8192), &v.width);
    if (key == "height") return Assign(Integer(line, key, value, 64, 8192), &v.height);
    if (key == "poses") return Assign(Integer(line, key, value, 1, 10000), &v.poses);
    if (key == "seed") {
      int seed = 0;
      if (Status st = Assign(Integer(line, key, value, 0, 2147483647), &seed); !st.ok()) return st;
      v.seed = static_cast<uint64_t>(seed);
      return OkStatus();
    }
    return Fail(line, fmt::format("unknown key '{}' in [virtual]", key));
  }

  Status CalibrationKey(int line, const std::string& key, const std::string& value) {
    if (key == "exports") {
      auto formats = ParseExportFormatList(value);
      if (!formats.ok()) {
        return Fail(line, fmt::format("[calibration] exports = '{}': {}", value, formats.error()));
      }
      config_.exports = std::move(*formats);
      return OkStatus();
    }
    return Fail(line, fmt::format("unknown key '{}' in [calibration]", key));
  }

  Status Path(int line, const std::string& key, const std::string& value,
              std::filesystem::path* target) {
    if (value.empty()) return Fail(line, fmt::format("{} is empty", key));
    *target = value;
    return OkStatus();
  }

  Expected<DaemonConfig> Finish() {
    if (!saw_daemon_) return MakeError(source_ + ": no [daemon] section");
    if (config_.field.empty()) return MakeError(source_ + ": [daemon] lacks 'field'");
    if (config_.virtual_rig && !config_.cameras.empty()) {
      return MakeError(source_ + ": [virtual] and [camera N] sections exclude each other");
    }
    if (config_.virtual_rig) {
      if (config_.master >= config_.virtual_rig->cameras) {
        return MakeError(fmt::format("{}: master {} is not one of the {} virtual cameras", source_,
                                     config_.master, config_.virtual_rig->cameras));
      }
      return std::move(config_);
    }
    if (config_.cameras.empty()) return MakeError(source_ + ": no [camera N] section");
    std::sort(config_.cameras.begin(), config_.cameras.end(),
              [](const CameraConfig& a, const CameraConfig& b) { return a.index < b.index; });
    std::set<std::string> ids;
    for (size_t i = 0; i < config_.cameras.size(); ++i) {
      const CameraConfig& cam = config_.cameras[i];
      if (cam.index != static_cast<int>(i)) {
        return MakeError(
            fmt::format("{}: cameras must be numbered 0..{} without gaps; [camera {}] "
                        "is missing",
                        source_, config_.cameras.size() - 1, i));
      }
      if (cam.id.empty()) return MakeError(fmt::format("{}: [camera {}] lacks 'id'", source_, i));
      if (!ids.insert(cam.id).second) {
        return MakeError(
            fmt::format("{}: [camera {}] has the id '{}' of another camera", source_, i, cam.id));
      }
    }
    if (config_.master >= static_cast<int>(config_.cameras.size())) {
      return MakeError(fmt::format("{}: master {} is not one of the {} cameras", source_,
                                   config_.master, config_.cameras.size()));
    }
    return std::move(config_);
  }

  std::string source_;
  DaemonConfig config_;
  bool saw_daemon_ = false;
  bool saw_calibration_ = false;
};

}  // namespace

Expected<DaemonConfig> ParseDaemonConfig(const std::string& text, const std::string& source) {
  return ConfigParser(source).Parse(text);
}

Expected<DaemonConfig> ReadDaemonConfig(const std::filesystem::path& path) {
  const auto text = ReadFile(path);
  if (!text.ok()) return MakeError(text.error());
  return ParseDaemonConfig(*text, path.string());
}

std::string_view TriggerModeName(TriggerMode mode) {
  switch (mode) {
    case TriggerMode::kManual:
      return "manual";
    case TriggerMode::kInterval:
      return "interval";
    case TriggerMode::kStill:
      return "still";
  }
  return "?";
}

}  // namespace rigcal::daemon
