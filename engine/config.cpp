// SPDX-License-Identifier: Apache-2.0
#include "engine/config.h"

#include <fmt/format.h>
#include <ini.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "calib/model/lens_models.h"
#include "util/atomic_file.h"

namespace rigcal::engine {
namespace {

std::string Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

// inih (as Debian builds it) ends a value at a ';' after whitespace; inside
// double quotes these stand in for ';' and '#' until the handler sees the
// value. Raw control bytes are refused before, so they cannot collide.
constexpr char kQuotedSemicolon = '\x01';
constexpr char kQuotedHash = '\x02';

class ConfigParser {
 public:
  explicit ConfigParser(std::string source) : source_(std::move(source)) {}

  // inih reads the lines through Reader (which also notes the section
  // headers: inih reports keys only) and hands every key to Key.
  Expected<DaemonConfig> Parse(const std::string& text) {
    text_ = text;
    const int syntax = ini_parse_stream(&ConfigParser::Reader, this, &ConfigParser::Handler, this);
    // inih goes on after a line it cannot parse: whichever came first counts.
    if (error_ && (syntax <= 0 || error_line_ <= syntax)) return MakeError(*error_);
    if (syntax > 0) {
      const std::string line = Trim(lines_[static_cast<size_t>(syntax - 1)]);
      if (!line.empty() && line.front() == '[') return Fail(syntax, "section header lacks ']'");
      return Fail(syntax, fmt::format("'{}' is not key = value", line));
    }
    if (syntax < 0) return MakeError(source_ + ": cannot be read");
    return Finish();
  }

 private:
  // fgets() for inih over the text: one line per call, its leading blanks
  // removed (inih would take an indented line for the continuation of the
  // previous value).
  static char* Reader(char* out, int size, void* self) {
    auto* p = static_cast<ConfigParser*>(self);
    if (p->error_ || p->at_ >= p->text_.size()) return nullptr;
    const size_t nl = p->text_.find('\n', p->at_);
    const size_t end = nl == std::string::npos ? p->text_.size() : nl;
    std::string line = p->text_.substr(p->at_, end - p->at_);
    p->at_ = end + 1;
    p->lines_.push_back(line);
    const int number = static_cast<int>(p->lines_.size());
    if (number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 BOM
    line = line.substr(std::min(line.size(), line.find_first_not_of(" \t")));
    if (static_cast<int>(line.size()) + 2 > size) {
      p->Stop(p->Fail(number, fmt::format("line longer than {} characters", size - 2)).message);
      return nullptr;
    }
    for (const char c : line) {
      if ((static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\r') || c == 0x7f) {
        p->Stop(p->Fail(number, "control character in the line").message);
        return nullptr;
      }
    }
    if (!line.empty() && line.front() == '[') {
      if (const Status st = p->Section(number, Trim(line)); !st.ok()) {
        p->Stop(st.error());
        return nullptr;
      }
    } else if (const size_t eq = line.find_first_of("=:"); eq != std::string::npos) {
      const size_t open = line.find_first_not_of(" \t", eq + 1);
      if (open != std::string::npos && line[open] == '"') {
        for (size_t i = open + 1; i < line.size() && line[i] != '"'; ++i) {
          if (line[i] == '\\' && i + 1 < line.size()) {
            ++i;
          } else if (line[i] == ';') {
            line[i] = kQuotedSemicolon;
          } else if (line[i] == '#') {
            line[i] = kQuotedHash;
          }
        }
      }
    }
    std::memcpy(out, line.data(), line.size());
    out[line.size()] = '\n';
    out[line.size() + 1] = '\0';
    return out;
  }

  static int Handler(void* self, const char* section, const char* name, const char* value) {
    auto* p = static_cast<ConfigParser*>(self);
    if (p->error_) return 0;
    const Status st = p->Key(section, name, value);
    if (!st.ok()) {
      p->Stop(st.error());
      return 0;
    }
    return 1;
  }

  // The first error ends the parse (Reader reads no further line).
  void Stop(std::string message) {
    error_ = std::move(message);
    error_line_ = line();
  }

  int line() const { return static_cast<int>(lines_.size()); }

  Status Section(int number, const std::string& header) {
    const size_t close = header.find(']');
    if (close == std::string::npos) return Fail(number, "section header lacks ']'");
    const std::string rest = Trim(std::string_view(header).substr(close + 1));
    if (!rest.empty() && rest.front() != '#' && rest.front() != ';') {
      return Fail(number, fmt::format("'{}' after the section header", rest));
    }
    const std::string name = Trim(std::string_view(header).substr(1, close - 1));
    seen_keys_.clear();
    if (name == "daemon") {
      if (saw_daemon_) return Fail(number, "second [daemon] section");
      saw_daemon_ = true;
      section_ = SectionKind::kDaemon;
      return OkStatus();
    }
    if (name == "virtual") {
      if (config_.virtual_rig) return Fail(number, "second [virtual] section");
      config_.virtual_rig = VirtualRigConfig{};
      section_ = SectionKind::kVirtual;
      return OkStatus();
    }
    if (name == "calibration") {
      if (saw_calibration_) return Fail(number, "second [calibration] section");
      saw_calibration_ = true;
      section_ = SectionKind::kCalibration;
      return OkStatus();
    }
    int index = -1;
    if (name.rfind("camera ", 0) == 0) {
      const std::string n = Trim(std::string_view(name).substr(7));
      const auto [ptr, ec] = std::from_chars(n.data(), n.data() + n.size(), index);
      if (ec != std::errc() || ptr != n.data() + n.size()) index = -1;
    }
    if (index < 0 || index > 255) {
      return Fail(number, fmt::format("unknown section [{}] (expected [daemon], [camera N], "
                                      "[virtual] or [calibration])",
                                      name));
    }
    if (camera_line_.count(index)) {
      return Fail(number, fmt::format("[camera {}] repeats the section of line {}", index,
                                      camera_line_[index]));
    }
    camera_line_[index] = number;
    config_.cameras.push_back(CameraSettings{});
    config_.cameras.back().index = index;
    camera_ = config_.cameras.size() - 1;
    section_ = SectionKind::kCamera;
    return OkStatus();
  }

  // A value as written: a trailing "# comment" (after whitespace, outside
  // quotes) removed, and a double-quoted value unquoted ("\"" and "\\"
  // inside). inih has removed a "; comment" already.
  Expected<std::string> Value(const std::string& raw) const {
    std::string v = raw;
    if (!v.empty() && v.front() == '"') {
      std::string out;
      size_t i = 1;
      for (; i < v.size() && v[i] != '"'; ++i) {
        char c = v[i];
        if (c == '\\' && i + 1 < v.size()) c = v[++i];
        out.push_back(c == kQuotedSemicolon ? ';' : c == kQuotedHash ? '#' : c);
      }
      if (i >= v.size()) return Fail(line(), "unterminated quote in the value");
      const std::string rest = Trim(std::string_view(v).substr(i + 1));
      if (!rest.empty() && rest.front() != '#') {
        return Fail(line(), fmt::format("'{}' after the quoted value", rest));
      }
      return out;
    }
    for (size_t i = 1; i < v.size(); ++i) {
      if (v[i] == '#' && (v[i - 1] == ' ' || v[i - 1] == '\t')) {
        v.resize(i);
        break;
      }
    }
    if (!v.empty() && v.front() == '#') v.clear();
    return Trim(v);
  }

  Status Key(const char* section, const char* name, const char* raw) {
    const int number = line();
    if (section_ == SectionKind::kNone || *section == '\0') {
      return Fail(number, "key before any [section]");
    }
    const std::string key = Trim(name);
    const auto value = Value(raw);
    if (!value.ok()) return value.failure();
    if (!seen_keys_.insert(key).second) return Fail(number, fmt::format("'{}' given twice", key));
    return section_ == SectionKind::kDaemon    ? DaemonKey(number, key, *value)
           : section_ == SectionKind::kVirtual ? VirtualKey(number, key, *value)
           : section_ == SectionKind::kCalibration
               ? CalibrationKey(number, key, *value)
               : CameraKey(number, key, *value, &config_.cameras[camera_]);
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
    if (!parsed.ok()) return parsed.failure();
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
    if (key == "judge_precision") {
      if (value != "true" && value != "false") {
        return Fail(line, fmt::format("judge_precision '{}' is not true or false", value));
      }
      c.live.judge_precision = value == "true";
      return OkStatus();
    }
    if (key == "max_projection_sigma_px") {
      return Assign(Number(line, key, value, 0.001, 100.0), &c.live.max_projection_sigma_px);
    }
    if (key == "uncertainty_distance_mm") {
      return Assign(Number(line, key, value, 1.0, 1e6), &c.live.uncertainty_distance_mm);
    }
    return Fail(line, fmt::format("unknown key '{}' in [daemon]", key));
  }

  Status CameraKey(int line, const std::string& key, const std::string& value,
                   CameraSettings* cam) {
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
    if (key == "model") {
      std::vector<std::string> choices;
      std::stringstream ss(value);
      std::string choice;
      while (std::getline(ss, choice, ',')) {
        choice = Trim(choice);
        const size_t colon = choice.find(':');
        const std::string name = colon == std::string::npos ? choice : choice.substr(colon + 1);
        if (!ParseLensModel(name)) {
          return Fail(line, fmt::format("[calibration] model = '{}': '{}' is not a lens model ({})",
                                        value, name, LensModelNames()));
        }
        choices.push_back(choice);
      }
      config_.lens_models = std::move(choices);
      return OkStatus();
    }
    if (key == "survey_out") {
      if (value.empty()) return OkStatus();  // none, as the example leaves it
      return Path(line, key, value, &config_.survey_out);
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
              [](const CameraSettings& a, const CameraSettings& b) { return a.index < b.index; });
    std::set<std::string> ids;
    for (size_t i = 0; i < config_.cameras.size(); ++i) {
      const CameraSettings& cam = config_.cameras[i];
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

  enum class SectionKind { kNone, kDaemon, kCamera, kVirtual, kCalibration };

  std::string source_;
  std::string text_;
  size_t at_ = 0;                   // Reader's position in text_
  std::vector<std::string> lines_;  // as read, for messages
  std::optional<std::string> error_;
  int error_line_ = 0;
  SectionKind section_ = SectionKind::kNone;
  size_t camera_ = 0;  // index into config_.cameras of the current [camera N]
  std::set<std::string> seen_keys_;
  std::map<int, int> camera_line_;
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
  if (!text.ok()) return text.failure();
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

}  // namespace rigcal::engine
