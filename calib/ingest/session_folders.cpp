// SPDX-License-Identifier: Apache-2.0
#include "calib/ingest/session_folders.h"

#include <algorithm>

#include "calib/epoch/epoch.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> SubFolders(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_directory(ec)) out.push_back(entry.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

bool HoldsEpochs(const fs::path& dir) {
  for (const fs::path& sub : SubFolders(dir)) {
    if (LooksLikeEpoch(sub)) return true;
  }
  return false;
}

}  // namespace

bool LooksLikeEpoch(const fs::path& dir) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name == "epoch.json" || (entry.is_regular_file(ec) && CameraIndexFromFileName(name))) {
      return true;
    }
  }
  return false;
}

Expected<SessionFolder> FindSessions(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return MakeError(dir.string() + ": no such directory");
  SessionFolder found;
  found.dir = dir;
  if (HoldsEpochs(dir)) {
    found.sessions = {dir};
    return found;
  }
  for (const fs::path& sub : SubFolders(dir)) {
    if (HoldsEpochs(sub)) {
      found.sessions.push_back(sub);
    } else {
      found.skipped.push_back(sub.filename().string());
    }
  }
  if (found.sessions.empty()) {
    return MakeError(dir.string() +
                     ": no epoch (a folder of cam<N>.jpg|png|pgm images) in it or in its "
                     "sub-folders");
  }
  found.holds_sessions = true;
  return found;
}

}  // namespace rigcal
