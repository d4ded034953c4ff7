// SPDX-License-Identifier: Apache-2.0
#pragma once
// The narrow seam between rigcal's V4L2 code and the kernel: the six system
// calls a V4L2 capture client makes. KernelV4l2Io forwards them to the kernel;
// MockV4l2Io (capture/mock/) implements the same calls with the kernel's
// semantics, so V4l2Device and the grabber run unchanged against either.
//
// Every call returns a non-negative result on success and -errno on failure
// (never sets errno for the caller to read, never throws).

#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <cstdint>

namespace rigcal::capture {

class V4l2Io {
 public:
  virtual ~V4l2Io() = default;

  // open(2): a file descriptor or -errno.
  virtual int Open(const char* path, int flags) = 0;
  // close(2): 0 or -errno.
  virtual int Close(int fd) = 0;
  // ioctl(2), retried on EINTR: 0 (or the ioctl's non-negative result) or -errno.
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  // mmap(2) of `length` bytes at `offset` of `fd`, shared, read/write:
  // 0 with *address set, or -errno.
  virtual int Mmap(int fd, size_t length, off_t offset, void** address) = 0;
  // munmap(2): 0 or -errno.
  virtual int Munmap(void* address, size_t length) = 0;
  // poll(2), retried on EINTR: the number of ready descriptors or -errno.
  // `timeout_ms` < 0 waits forever.
  virtual int Poll(pollfd* fds, nfds_t count, int timeout_ms) = 0;
  // CLOCK_MONOTONIC now, in nanoseconds: the clock DQBUF timestamps use.
  virtual int64_t MonotonicNowNs() = 0;
};

// The real kernel.
class KernelV4l2Io final : public V4l2Io {
 public:
  int Open(const char* path, int flags) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* arg) override;
  int Mmap(int fd, size_t length, off_t offset, void** address) override;
  int Munmap(void* address, size_t length) override;
  int Poll(pollfd* fds, nfds_t count, int timeout_ms) override;
  int64_t MonotonicNowNs() override;
};

// The process-wide kernel seam.
V4l2Io& KernelIo();

}  // namespace rigcal::capture
