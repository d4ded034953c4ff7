// SPDX-License-Identifier: Apache-2.0
#pragma once
// The daemon's store of captured epochs: one session directory per run of
// the daemon, one epoch directory per epoch, as docs/formats.md lays them out
// (<session>/<epoch-id>/cam<N>.jpg + epoch.json).
//
// Each epoch is published whole (util/atomic_file.h): a crash or a power cut
// never leaves a partial epoch visible. A session or an epoch is never
// overwritten. A full disk stops storing (reported), not capturing; storing
// resumes by itself once space is free again. The store logs each change of
// that state once (full: error; free again: warning); the refusals while
// full carry ENOSPC for callers to keep quiet about. A session folder that
// is removed while the daemon runs is made again at the next epoch (said
// once: the epochs stored before are gone with it); while it cannot be
// made, storing is refused and `folder_missing()` says so, logged once per
// change of that state too.
//
// One thread at a time stores (the daemon's EpochPipeline sees to it); the
// counters may be read from any thread.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "util/atomic_file.h"
#include "util/expected.h"

namespace rigcal::engine {

class EpochStore {
 public:
  using DirectoryWriter =
      std::function<Status(const std::filesystem::path& parent, const std::string& name,
                           const std::vector<NamedBytes>&)>;
  // Free bytes on the file system holding a path.
  using FreeSpace = std::function<uint64_t(const std::filesystem::path&)>;

  // Creates `root/session_name` (or `session_name-2`, `-3`, ... when taken)
  // and removes temporaries that an interrupted run left in `root`.
  static Expected<std::unique_ptr<EpochStore>> Create(
      const std::filesystem::path& root, const std::string& session_name,
      DirectoryWriter writer = WriteDirectoryAtomically, FreeSpace free_space = nullptr);

  // The id the next stored epoch gets ("e0000", "e0001", ...).
  std::string NextEpochId() const;  // only meaningful on the storing thread

  // Publishes the epoch `NextEpochId()` holding `files`. While the disk is
  // full, refuses without touching the disk until the free space exceeds
  // what the epoch needs plus a margin.
  Expected<std::string> Store(const std::vector<NamedBytes>& files);

  bool disk_full() const { return disk_full_; }
  bool folder_missing() const { return folder_missing_; }
  // True while storing is refused for a reason the store has logged already
  // (a full disk, a session folder that cannot be made again).
  bool refusing() const { return disk_full_ || folder_missing_; }
  int stored() const { return next_index_; }
  const std::filesystem::path& session_dir() const { return session_dir_; }
  std::string session_name() const { return session_dir_.filename().string(); }

  // Bytes kept free beyond an epoch's size before storing resumes.
  static constexpr uint64_t kResumeMarginBytes = 64ull << 20;

 private:
  EpochStore(std::filesystem::path session_dir, DirectoryWriter writer, FreeSpace free_space);
  Status EnsureSessionFolder();

  std::filesystem::path session_dir_;
  DirectoryWriter writer_;
  FreeSpace free_space_;
  std::atomic<int> next_index_{0};
  std::atomic<bool> disk_full_{false};
  std::atomic<bool> folder_missing_{false};
};

// A session name from the wall-clock time: "s20261214-071230".
std::string SessionNameNow();

}  // namespace rigcal::engine
