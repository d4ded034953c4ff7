#include "util/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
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
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  const std::filesystem::path tmp = TemporaryBeside(dir / path.filename());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return MakeError(tmp.string() + ": cannot create: " + ErrnoText(errno));

  auto fail = [&](const std::string& what, int err) -> Status {
    ::close(fd);
    ::unlink(tmp.c_str());
    return MakeError(path.string() + ": " + what + ": " + ErrnoText(err));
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
      path, std::span<const std::byte>(reinterpret_cast<const std::byte*>(text.data()), text.size()));
}

Expected<std::string> ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(path.string() + ": cannot open: " + ErrnoText(errno));
  std::ostringstream content;
  content << in.rdbuf();
  if (in.bad()) return MakeError(path.string() + ": read failed");
  return content.str();
}

}  // namespace rigcal
