// SPDX-License-Identifier: Apache-2.0
#include "engine/epoch_store.h"

#include <fmt/format.h>
#include <sys/stat.h>
#include <sys/statvfs.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "util/log.h"

namespace rigcal::engine {
namespace {

uint64_t StatvfsFreeBytes(const std::filesystem::path& path) {
  struct statvfs s {};
  if (::statvfs(path.c_str(), &s) != 0) return 0;
  return static_cast<uint64_t>(s.f_bavail) * s.f_frsize;
}

}  // namespace

std::string SessionNameNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::localtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "s%Y%m%d-%H%M%S", &tm);
  return buf;
}

Expected<std::unique_ptr<EpochStore>> EpochStore::Create(const std::filesystem::path& root,
                                                         const std::string& session_name,
                                                         DirectoryWriter writer,
                                                         FreeSpace free_space) {
  std::error_code ec;
  std::filesystem::create_directories(root, ec);
  if (ec) return MakeError(root.string() + ": cannot create: " + ec.message(), ec.value());
  // Temporaries an interrupted run left: session directories being created,
  // and epochs being written in earlier sessions.
  RemoveStaleTemporaries(root);
  for (const auto& entry : std::filesystem::directory_iterator(root, ec)) {
    if (entry.is_directory(ec)) RemoveStaleTemporaries(entry.path());
  }
  // mkdir() is the claim: it fails when another run took the name first.
  for (int attempt = 1; attempt < 1000; ++attempt) {
    const std::string name =
        attempt == 1 ? session_name : fmt::format("{}-{}", session_name, attempt);
    const std::filesystem::path dir = root / name;
    if (::mkdir(dir.c_str(), 0750) == 0) {
      if (auto st = FsyncPath(root); !st.ok()) return st.failure();
      return std::unique_ptr<EpochStore>(new EpochStore(
          dir, std::move(writer), free_space ? std::move(free_space) : StatvfsFreeBytes));
    }
    if (errno != EEXIST) {
      const int err = errno;
      return MakeError(dir.string() + ": cannot create session: " + std::strerror(err), err);
    }
  }
  return MakeError(root.string() + ": no free session name for " + session_name);
}

// Someone removed the session folder (or the whole output folder) while the
// daemon ran: storing into it would fail at every trigger from now on.
Status EpochStore::EnsureSessionFolder() {
  std::error_code ec;
  if (std::filesystem::is_directory(session_dir_, ec)) return OkStatus();
  std::filesystem::create_directories(session_dir_, ec);
  if (ec) {
    const std::string why = fmt::format(
        "{}: the session folder is gone and cannot be made again: {}; epochs are not stored "
        "until it can",
        session_dir_.string(), ec.message());
    if (!folder_missing_.exchange(true)) Log()->error("{}", why);
    return MakeError(why, ENOENT);
  }
  folder_missing_ = false;
  Log()->warn(
      "{}: the session folder was removed while running; made again, storing goes on from epoch "
      "{} (the {} stored before are gone with it)",
      session_dir_.string(), NextEpochId(), next_index_.load());
  return OkStatus();
}

EpochStore::EpochStore(std::filesystem::path session_dir, DirectoryWriter writer,
                       FreeSpace free_space)
    : session_dir_(std::move(session_dir)),
      writer_(std::move(writer)),
      free_space_(std::move(free_space)) {}

std::string EpochStore::NextEpochId() const { return fmt::format("e{:04d}", next_index_.load()); }

Expected<std::string> EpochStore::Store(const std::vector<NamedBytes>& files) {
  uint64_t bytes = 0;
  for (const NamedBytes& f : files) bytes += f.bytes.size();
  if (disk_full_) {
    if (free_space_(session_dir_) < bytes + kResumeMarginBytes) {
      return MakeError(session_dir_.string() + ": disk full; epoch not stored", ENOSPC);
    }
    disk_full_ = false;
    Log()->warn("{}: space is free again; storing resumes", session_dir_.string());
  }
  if (Status st = EnsureSessionFolder(); !st.ok()) return st.failure();
  const std::string id = NextEpochId();
  const Status st = writer_(session_dir_, id, files);
  if (!st.ok()) {
    if (st.error_code() == ENOSPC || st.error_code() == EDQUOT) {
      disk_full_ = true;
      // Said once, when the state changes, not at every trigger after.
      Log()->error("{}: disk full; epoch {} not stored, storing stops until space is freed",
                   session_dir_.string(), id);
      return MakeError(session_dir_.string() + ": disk full; epoch " + id +
                           " not stored, storing stops until space is freed",
                       ENOSPC);
    }
    return st.failure();
  }
  ++next_index_;
  return id;
}

}  // namespace rigcal::engine
