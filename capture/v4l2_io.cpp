// SPDX-License-Identifier: Apache-2.0
#include "capture/v4l2_io.h"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <ctime>

namespace rigcal::capture {

int KernelV4l2Io::Open(const char* path, int flags) {
  const int fd = ::open(path, flags | O_CLOEXEC);
  return fd < 0 ? -errno : fd;
}

int KernelV4l2Io::Close(int fd) { return ::close(fd) < 0 ? -errno : 0; }

int KernelV4l2Io::Ioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r < 0 && errno == EINTR);
  return r < 0 ? -errno : r;
}

int KernelV4l2Io::Mmap(int fd, size_t length, off_t offset, void** address) {
  void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
  if (p == MAP_FAILED) return -errno;
  *address = p;
  return 0;
}

int KernelV4l2Io::Munmap(void* address, size_t length) {
  return ::munmap(address, length) < 0 ? -errno : 0;
}

int KernelV4l2Io::Poll(pollfd* fds, nfds_t count, int timeout_ms) {
  // A signal restarts the wait with the full timeout; capture loops poll with
  // short timeouts, so the extra wait is bounded and simpler than re-timing.
  int r;
  do {
    r = ::poll(fds, count, timeout_ms);
  } while (r < 0 && errno == EINTR);
  return r < 0 ? -errno : r;
}

int64_t KernelV4l2Io::MonotonicNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

V4l2Io& KernelIo() {
  static KernelV4l2Io io;
  return io;
}

}  // namespace rigcal::capture
