// SPDX-License-Identifier: Apache-2.0
// powercut_epoch_check: what a power cut left on the disk, one line per thing,
// for tests/tools/rigcald/powercut/powercut_test.sh to compare with what
// rigcald reported before the cut.
//
//   powercut_epoch_check SESSIONS_DIR CALIBRATION_DIR [--temporaries-only]
//
// Prints, for every visible epoch directory `<session>/<epoch>`:
//   PC-EPOCH <session>/<epoch> ok <cameras>
//   PC-EPOCH <session>/<epoch> BAD <why>
// for every hidden temporary (".<name>.tmp.<random>") under either directory:
//   PC-TEMP <path relative to its directory>
// and for the calibration: PC-RESULT none | ok <cameras> <size> | BAD <why>.
// An epoch is whole when its epoch.json parses as rigcal.epoch/1 naming
// itself, and every image it names exists as a regular file holding a whole
// JPEG (SOI first, EOI last, libturbojpeg decodes every scan line without a
// warning) of the size epoch.json gives. Only the newest session (the one
// the last cut interrupted) is decoded in full; older ones, checked whole
// after their own cut, get the header and EOI check. It links no OpenCV:
// under TCG, each boot of the guest pays for every library it loads and
// every pixel it decodes. --temporaries-only lists the PC-TEMP lines alone. Exit status 0 when
// everything visible is whole, 1 when anything is not, 2 on a usage error.

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <turbojpeg.h>

#include "util/atomic_file.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::vector<fs::directory_entry> Sorted(const fs::path& dir) {
  std::vector<fs::directory_entry> entries;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) entries.push_back(entry);
  std::sort(entries.begin(), entries.end(),
            [](const auto& a, const auto& b) { return a.path().filename() < b.path().filename(); });
  return entries;
}

// Empty when `jpeg` is a whole width x height JPEG; otherwise why not.
std::string CheckJpeg(const std::string& jpeg, int width, int height, bool decode) {
  const auto* data = reinterpret_cast<const unsigned char*>(jpeg.data());
  const size_t size = jpeg.size();
  if (size < 4 || data[0] != 0xFF || data[1] != 0xD8) return "no JPEG start (SOI)";
  if (data[size - 2] != 0xFF || data[size - 1] != 0xD9) return "no JPEG end (EOI): cut short";
  tjhandle tj = tjInitDecompress();
  if (!tj) return "libturbojpeg: no decompressor";
  int w = 0, h = 0, subsampling = 0, colourspace = 0;
  std::string why;
  if (tjDecompressHeader3(tj, data, size, &w, &h, &subsampling, &colourspace) != 0) {
    why = std::string("bad JPEG header: ") + tjGetErrorStr2(tj);
  } else if (w != width || h != height) {
    why = "not the size epoch.json gives";
  } else if (decode) {
    std::vector<unsigned char> grey(static_cast<size_t>(w) * static_cast<size_t>(h));
    // Strict: a warning (corrupt or missing data) counts as a failure.
    if (tjDecompress2(tj, data, size, grey.data(), w, 0, h, TJPF_GRAY, TJFLAG_STOPONWARNING) != 0)
      why = std::string("does not decode whole: ") + tjGetErrorStr2(tj);
  }
  tjDestroy(tj);
  return why;
}

// Empty when the epoch is whole; otherwise why not.
std::string CheckEpoch(const fs::path& dir, bool decode, int* cameras) {
  auto text = rigcal::ReadFile(dir / "epoch.json");
  if (!text.ok()) return text.error();
  const json doc = json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return "epoch.json does not parse (cut short?)";
  if (doc.value("format", "") != "rigcal.epoch/1")
    return "epoch.json: format is not rigcal.epoch/1";
  if (doc.value("id", "") != dir.filename().string())
    return "epoch.json: id is not the directory's";
  if (!doc.contains("cameras") || !doc["cameras"].is_array() || doc["cameras"].empty())
    return "epoch.json: no cameras";
  for (const json& cam : doc["cameras"]) {
    const std::string image = cam.value("image", "");
    if (image.empty() || image.find('/') != std::string::npos)
      return "epoch.json: a bad image name";
    const fs::path path = dir / image;
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return image + " is missing";
    auto bytes = rigcal::ReadFile(path);
    if (!bytes.ok()) return bytes.error();
    if (const std::string why =
            CheckJpeg(*bytes, cam.value("width", -1), cam.value("height", -1), decode);
        !why.empty()) {
      return image + ": " + why;
    }
  }
  *cameras = static_cast<int>(doc["cameras"].size());
  return {};
}

void ListTemporaries(const fs::path& root, const fs::path& dir, bool* any) {
  for (const auto& entry : Sorted(dir)) {
    const std::string name = entry.path().filename().string();
    if (rigcal::IsAtomicTemporaryName(name)) {
      std::cout << "PC-TEMP " << fs::relative(entry.path(), root).string() << '\n';
      *any = true;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const bool temporaries_only = argc == 4 && std::string(argv[3]) == "--temporaries-only";
  if (argc != 3 && !temporaries_only) {
    std::cerr << "usage: powercut_epoch_check SESSIONS_DIR CALIBRATION_DIR [--temporaries-only]\n";
    return 2;
  }
  const fs::path sessions = argv[1];
  const fs::path calibration = argv[2];
  bool bad = false;
  bool temporaries = false;
  int epochs = 0;
  ListTemporaries(sessions, sessions, &temporaries);
  std::vector<fs::path> session_dirs;
  for (const auto& session : Sorted(sessions)) {
    const std::string name = session.path().filename().string();
    if (session.is_directory() && !rigcal::IsAtomicTemporaryName(name))
      session_dirs.push_back(session.path());
  }
  for (const fs::path& session : session_dirs) ListTemporaries(sessions, session, &temporaries);
  ListTemporaries(calibration, calibration, &temporaries);
  if (temporaries_only) return 0;
  for (const fs::path& session : session_dirs) {
    const std::string name = session.filename().string();
    const bool decode = session == session_dirs.back();
    for (const auto& epoch : Sorted(session)) {
      const std::string id = epoch.path().filename().string();
      if (rigcal::IsAtomicTemporaryName(id)) continue;
      int cameras = 0;
      const std::string why = CheckEpoch(epoch.path(), decode, &cameras);
      std::cout << "PC-EPOCH " << name << '/' << id << (why.empty() ? " ok " : " BAD ")
                << (why.empty() ? std::to_string(cameras) : why) << '\n';
      bad |= !why.empty();
      ++epochs;
    }
  }
  const fs::path result = calibration / "result.json";
  std::error_code ec;
  if (!fs::exists(result, ec)) {
    std::cout << "PC-RESULT none\n";
  } else {
    auto text = rigcal::ReadFile(result);
    const json doc = text.ok() ? json::parse(*text, nullptr, /*allow_exceptions=*/false)
                               : json(json::value_t::discarded);
    if (doc.is_discarded() || doc.value("format", "") != "rigcal.calibration/1" ||
        !doc.contains("cameras") || doc["cameras"].empty()) {
      std::cout << "PC-RESULT BAD result.json is not a whole calibration\n";
      bad = true;
    } else {
      std::cout << "PC-RESULT ok " << doc["cameras"].size() << ' ' << text->size() << '\n';
    }
  }
  std::cout << "PC-CHECKED " << epochs << " epochs" << (bad ? ", some BAD" : "") << '\n';
  return bad ? 1 : 0;
}
