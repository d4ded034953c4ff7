// SPDX-License-Identifier: Apache-2.0
#pragma once
// What a `--sessions DIR` of rigcal calibrate names: one session (a folder
// of epoch folders, docs/formats.md "Epoch directory"), or a folder of sessions
// (the layout rigcal capture and rigcald write: <out>/<session>/<epoch>/),
// each of which is one batch.

#include <filesystem>
#include <string>
#include <vector>

#include "util/expected.h"

namespace rigcal {

struct SessionFolder {
  std::filesystem::path dir;                    // as given
  bool holds_sessions = false;                  // a folder of sessions
  std::vector<std::filesystem::path> sessions;  // the sessions, sorted; {dir} for a session
  std::vector<std::string> skipped;             // sub-folders that are no session
};

// True when `dir` holds a file cam<N>.jpg|png|pgm or epoch.json: an epoch.
bool LooksLikeEpoch(const std::filesystem::path& dir);

// Errors: "<dir>: no such directory", "<dir>: no epoch (a folder of
// cam<N>.jpg|png|pgm images) in it or in its sub-folders".
Expected<SessionFolder> FindSessions(const std::filesystem::path& dir);

}  // namespace rigcal
