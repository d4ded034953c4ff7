// SPDX-License-Identifier: Apache-2.0
#include "util/atomic_file.h"
#include "util/atomic_directory.h"

#include "util/checked_file.h"

#include <fcntl.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <random>
#include <sstream>

namespace rigcal {
namespace {

std::string ErrnoText(int err) { return std::strerror(err); }

// The temporary lives beside the destination so rename() never crosses a
// file system; the random suffix keeps concurrent writers apart.
std::filesystem::path TemporaryBeside(const std::filesystem::path& path) {
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  std::ostringstream name;
  name << '.' << path.filename().string() << ".tmp." << std::hex << rng();
  return path.parent_path() / name.str();
}

}  // namespace

Status FsyncPath(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return MakeError(path.string() + ": cannot open for fsync: " + ErrnoText(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) return MakeError(path.string() + ": fsync failed: " + ErrnoText(err));
  return OkStatus();
}

Status WriteFileAtomically(const std::filesystem::path& path, std::span<const std::byte> bytes) {
  if (const Status s = CheckReplaceable(path); !s.ok()) return s;
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  const std::filesystem::path tmp = TemporaryBeside(dir / path.filename());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    return MakeError(
        path.string() + ": cannot create a file in " + dir.string() + ": " + ErrnoText(err), err);
  }

  auto fail = [&](const std::string& what, int err) -> Status {
    ::close(fd);
    ::unlink(tmp.c_str());
    return MakeError(path.string() + ": " + what + ": " + ErrnoText(err), err);
  };

  const std::byte* data = bytes.data();
  size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail("write failed", errno);
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) return fail("fsync failed", errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return MakeError(path.string() + ": close failed: " + ErrnoText(err));
  }
  if (::rename(tmp.c_str(), (dir / path.filename()).c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return MakeError(path.string() + ": rename failed: " + ErrnoText(err));
  }
  return FsyncPath(dir);
}

Status WriteFileAtomically(const std::filesystem::path& path, std::string_view text) {
  return WriteFileAtomically(
      path,
      std::span<const std::byte>(reinterpret_cast<const std::byte*>(text.data()), text.size()));
}

namespace {

// Writes `files` into a new hidden temporary directory beside
// parent/name and fsyncs it; returns its path. On failure nothing is left.
Expected<std::filesystem::path> WriteTemporaryDirectory(const std::filesystem::path& parent,
                                                        const std::string& name,
                                                        const std::vector<NamedBytes>& files) {
  namespace fs = std::filesystem;
  const fs::path final_dir = parent / name;
  const fs::path tmp = TemporaryBeside(final_dir);
  if (::mkdir(tmp.c_str(), 0755) != 0) {
    const int err = errno;
    return MakeError(tmp.string() + ": cannot create: " + ErrnoText(err), err);
  }
  auto fail = [&](const std::string& what, int err = 0) -> Error {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    return MakeError(what, err);
  };
  for (const NamedBytes& file : files) {
    if (file.name.empty() || file.name.find('/') != std::string::npos) {
      return fail(final_dir.string() + ": bad file name '" + file.name + "'");
    }
    const fs::path path = tmp / file.name;
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
      const int err = errno;
      return fail(final_dir.string() + "/" + file.name + ": " + ErrnoText(err), err);
    }
    const std::byte* data = file.bytes.data();
    size_t left = file.bytes.size();
    int err = 0;
    while (left > 0 && err == 0) {
      const ssize_t n = ::write(fd, data, left);
      if (n < 0) {
        if (errno != EINTR) err = errno;
        continue;
      }
      data += n;
      left -= static_cast<size_t>(n);
    }
    if (err == 0 && ::fsync(fd) != 0) err = errno;
    if (::close(fd) != 0 && err == 0) err = errno;
    if (err != 0) return fail(final_dir.string() + "/" + file.name + ": " + ErrnoText(err), err);
  }
  if (auto st = FsyncPath(tmp); !st.ok()) return fail(st.error());
  return tmp;
}

}  // namespace

Status WriteDirectoryAtomically(const std::filesystem::path& parent, const std::string& name,
                                const std::vector<NamedBytes>& files) {
  namespace fs = std::filesystem;
  const fs::path final_dir = parent / name;
  std::error_code ec;
  if (fs::exists(final_dir, ec)) {
    return MakeError(final_dir.string() + ": exists already; not overwriting it");
  }
  auto written = WriteTemporaryDirectory(parent, name, files);
  if (!written.ok()) return written.failure();
  const fs::path tmp = *written;
  auto fail = [&](const std::string& what, int err = 0) -> Status {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    return MakeError(what, err);
  };
  // rename() of a directory onto an existing one succeeds when the target is
  // empty; RENAME_NOREPLACE keeps a concurrent writer's epoch intact.
  if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, final_dir.c_str(), RENAME_NOREPLACE) != 0) {
    const int err = errno;
    return fail(
        final_dir.string() + ": " +
            (err == EEXIST ? std::string("exists already; not overwriting it") : ErrnoText(err)),
        err);
  }
  return FsyncPath(parent);
}

Status ReplaceDirectoryAtomically(const std::filesystem::path& parent, const std::string& name,
                                  const std::vector<NamedBytes>& files) {
  namespace fs = std::filesystem;
  const fs::path final_dir = parent / name;
  std::error_code ec;
  if (!fs::exists(final_dir, ec)) return WriteDirectoryAtomically(parent, name, files);
  if (!fs::is_directory(final_dir, ec)) {
    return MakeError(final_dir.string() + ": exists and is not a directory; not replacing it");
  }
  auto written = WriteTemporaryDirectory(parent, name, files);
  if (!written.ok()) return written.failure();
  const fs::path tmp = *written;
  if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, final_dir.c_str(), RENAME_EXCHANGE) != 0) {
    const int err = errno;
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    return MakeError(final_dir.string() + ": cannot replace: " + ErrnoText(err), err);
  }
  // `tmp` now holds the old directory; the new one is in place.
  if (Status st = FsyncPath(parent); !st.ok()) return st;
  fs::remove_all(tmp, ec);
  if (ec)
    return MakeError(tmp.string() + ": cannot remove the replaced directory: " + ec.message());
  return OkStatus();
}

Status CheckReplaceable(const std::filesystem::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return OkStatus();  // nothing there (or a dangling link)
  if (S_ISREG(st.st_mode)) return OkStatus();
  const char* what = S_ISDIR(st.st_mode)    ? "a folder"
                     : S_ISFIFO(st.st_mode) ? "a FIFO"
                     : S_ISSOCK(st.st_mode) ? "a socket"
                     : S_ISCHR(st.st_mode)  ? "a character device"
                     : S_ISBLK(st.st_mode)  ? "a block device"
                                            : "not a regular file";
  return MakeError(path.string() + ": is " + what +
                       ", not a regular file; nothing is written over it: give a file's path",
                   EEXIST);
}

Status RefuseOutputOverInput(
    std::string_view what, const std::filesystem::path& out,
    std::initializer_list<std::pair<std::string_view, std::filesystem::path>> inputs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const auto& [input_what, input] : inputs) {
    if (input.empty() || out.empty()) continue;
    bool same = false;
    if (fs::exists(out, ec) && fs::exists(input, ec)) {
      same = fs::equivalent(out, input, ec);
    } else {
      same = fs::weakly_canonical(out, ec) == fs::weakly_canonical(input, ec);
    }
    if (same) {
      return MakeError(std::string(what) + " " + out.string() + " is the " +
                           std::string(input_what) + " file; give another path",
                       EEXIST);
    }
  }
  return OkStatus();
}

Status RefuseToReplaceForeign(const std::filesystem::path& out, std::string_view mark,
                              std::string_view kind) {
  if (const Status s = CheckReplaceable(out); !s.ok()) return s;
  struct stat st {};
  if (::stat(out.c_str(), &st) != 0 || st.st_size == 0) return OkStatus();
  const auto text = ReadFile(out);
  if (text.ok() && text->find(mark) != std::string::npos) return OkStatus();
  return MakeError(out.string() + ": exists and is not " + std::string(kind) +
                       "; nothing is written over it (remove it, or give another path)",
                   EEXIST);
}

Status CheckWritable(const std::filesystem::path& path) {
  if (path.empty()) return MakeError("an empty path where a file to write was expected", EINVAL);
  if (!path.has_filename())
    return MakeError(path.string() + ": names a folder, not a file to write", EISDIR);
  if (const Status s = CheckReplaceable(path); !s.ok()) return s;
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) {
    const int err = errno;
    return MakeError(path.string() + ": folder " + dir.string() + " " +
                         (err == ENOENT ? std::string("does not exist") : ErrnoText(err)),
                     err);
  }
  if (!S_ISDIR(st.st_mode)) {
    return MakeError(path.string() + ": " + dir.string() + " is not a folder", ENOTDIR);
  }
  const std::filesystem::path probe = TemporaryBeside(dir / path.filename());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    return MakeError(
        path.string() + ": cannot write into folder " + dir.string() + ": " + ErrnoText(err), err);
  }
  ::close(fd);
  ::unlink(probe.c_str());
  return OkStatus();
}

int RemoveStaleTemporariesOf(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  const fs::path dir = path.has_parent_path() ? path.parent_path() : ".";
  const std::string prefix = "." + path.filename().string() + ".tmp.";
  std::error_code ec;
  int removed = 0;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.path().filename().string().rfind(prefix, 0) != 0) continue;
    std::error_code rm;
    if (entry.is_regular_file(rm) && fs::remove(entry.path(), rm)) ++removed;
  }
  return removed;
}

bool IsAtomicTemporaryName(const std::string& name) {
  return !name.empty() && name[0] == '.' && name.find(".tmp.") != std::string::npos;
}

int RemoveStaleTemporaries(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  int removed = 0;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (IsAtomicTemporaryName(entry.path().filename().string())) {
      std::error_code rm;
      fs::remove_all(entry.path(), rm);
      if (!rm) ++removed;
    }
  }
  return removed;
}

Expected<std::string> ReadFile(const std::filesystem::path& path) {
  return ReadFile(path, kMaxReadFileBytes);
}

Expected<std::string> ReadFile(const std::filesystem::path& path, uint64_t max_bytes) {
  // O_NONBLOCK: opening a FIFO with no writer would otherwise wait forever.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) {
    const int err = errno;
    return MakeError(path.string() + ": cannot open: " + ErrnoText(err), err);
  }
  auto fail = [&](const std::string& what, int err = 0) -> Expected<std::string> {
    ::close(fd);
    return MakeError(path.string() + ": " + what, err);
  };
  struct stat st {};
  if (::fstat(fd, &st) != 0) return fail("cannot stat: " + ErrnoText(errno), errno);
  if (S_ISDIR(st.st_mode)) return fail("is a directory, not a file");
  if (!S_ISREG(st.st_mode)) return fail("not a regular file (a device, FIFO or socket)");
  const auto size = static_cast<uint64_t>(st.st_size);
  auto too_big = [&](uint64_t bytes) {
    return fail("file of " + std::to_string(bytes) + " bytes is larger than the limit of " +
                std::to_string(max_bytes) + " bytes");
  };
  if (size > max_bytes) return too_big(size);
  std::string content(static_cast<size_t>(size), '\0');
  size_t done = 0;
  while (true) {
    if (done == content.size()) {
      // The file may have grown since fstat: read on, within the limit.
      if (content.size() >= max_bytes) {
        char probe;
        const ssize_t n = ::read(fd, &probe, 1);
        if (n > 0) return too_big(content.size() + 1);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) return fail("read failed: " + ErrnoText(errno), errno);
        break;
      }
      content.resize(std::min<uint64_t>(max_bytes, content.size() + 65536));
    }
    const ssize_t n = ::read(fd, content.data() + done, content.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return fail("read failed: " + ErrnoText(errno), errno);
    if (n == 0) break;
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  content.resize(done);
  return content;
}

}  // namespace rigcal
