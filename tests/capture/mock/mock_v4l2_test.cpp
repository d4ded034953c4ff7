// SPDX-License-Identifier: Apache-2.0
// The mock speaks the kernel's V4L2 dialect: these tests drive it with raw
// ioctls, the way a client that gets things wrong would.
#include "capture/mock/mock_v4l2.h"

#include <fcntl.h>
#include <gtest/gtest.h>

namespace rigcal::capture {
namespace {

class MockV4l2Test : public ::testing::Test {
 protected:
  void SetUp() override {
    camera_ = io_.AddCamera("/dev/video0");
    fd_ = io_.Open("/dev/video0", O_RDWR | O_NONBLOCK);
    ASSERT_GE(fd_, 0);
  }
  int RequestBuffers(uint32_t count, int fd = -1, uint32_t memory = V4L2_MEMORY_MMAP) {
    v4l2_requestbuffers req{};
    req.count = count;
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = memory;
    const int r = io_.Ioctl(fd < 0 ? fd_ : fd, VIDIOC_REQBUFS, &req);
    granted_ = req.count;
    return r;
  }
  int Buffer(unsigned long request, uint32_t index, v4l2_buffer* out = nullptr) {
    v4l2_buffer b{};
    b.index = index;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    const int r = io_.Ioctl(fd_, request, &b);
    if (out) *out = b;
    return r;
  }
  int Stream(unsigned long request) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    return io_.Ioctl(fd_, request, &type);
  }
  // Queues `count` buffers and starts streaming.
  void Start(uint32_t count) {
    ASSERT_EQ(RequestBuffers(count), 0);
    for (uint32_t i = 0; i < count; ++i) ASSERT_EQ(Buffer(VIDIOC_QBUF, i), 0);
    ASSERT_EQ(Stream(VIDIOC_STREAMON), 0);
  }
  short PollOnce(int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    io_.Poll(&p, 1, timeout_ms);
    return p.revents;
  }

  MockV4l2Io io_{std::make_shared<TestPatternGenerator>()};
  int camera_ = 0;
  int fd_ = -1;
  uint32_t granted_ = 0;
};

TEST_F(MockV4l2Test, ReqbufsChecksMemoryTypeAndClampsTheCount) {
  EXPECT_EQ(RequestBuffers(4, -1, V4L2_MEMORY_USERPTR), -EINVAL);
  EXPECT_EQ(RequestBuffers(1), 0);
  EXPECT_EQ(granted_, 2u);
  EXPECT_EQ(RequestBuffers(100), 0);
  EXPECT_EQ(granted_, 32u);
  EXPECT_EQ(RequestBuffers(0), 0);
}

TEST_F(MockV4l2Test, BufferOwnershipFollowsVb2) {
  ASSERT_EQ(RequestBuffers(4), 0);
  EXPECT_EQ(Buffer(VIDIOC_QBUF, 4), -EINVAL);  // no such buffer
  EXPECT_EQ(Buffer(VIDIOC_QBUF, 0), 0);
  EXPECT_EQ(Buffer(VIDIOC_QBUF, 0), -EINVAL);   // already queued
  EXPECT_EQ(Buffer(VIDIOC_DQBUF, 0), -EINVAL);  // not streaming
  v4l2_buffer info{};
  ASSERT_EQ(Buffer(VIDIOC_QUERYBUF, 0, &info), 0);
  EXPECT_TRUE(info.flags & V4L2_BUF_FLAG_QUEUED);
  void* address = nullptr;
  ASSERT_EQ(io_.Mmap(fd_, info.length, info.m.offset, &address), 0);
  EXPECT_EQ(io_.Mmap(fd_, info.length, 12345, &address), -EINVAL);
  // Another file handle can neither take nor touch the queue.
  const int other = io_.Open("/dev/video0", O_RDWR | O_NONBLOCK);
  EXPECT_EQ(RequestBuffers(4, other), -EBUSY);
  // Buffers cannot be freed while mapped.
  EXPECT_EQ(RequestBuffers(0), -EBUSY);
  EXPECT_EQ(io_.Munmap(address, info.length), 0);
  EXPECT_EQ(io_.Munmap(address, info.length), -EINVAL);
  EXPECT_EQ(RequestBuffers(0), 0);
  EXPECT_EQ(io_.Close(other), 0);
}

TEST_F(MockV4l2Test, DqbufIsEagainUntilAFrameIsDue) {
  Start(4);
  EXPECT_EQ(Buffer(VIDIOC_DQBUF, 0), -EAGAIN);
  EXPECT_EQ(PollOnce(0), 0);
  EXPECT_EQ(PollOnce(100), POLLIN);
  v4l2_buffer b{};
  ASSERT_EQ(Buffer(VIDIOC_DQBUF, 0, &b), 0);
  EXPECT_EQ(b.sequence, 0u);
  EXPECT_GT(b.bytesused, 0u);
  EXPECT_EQ(b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK,
            static_cast<uint32_t>(V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC));
  EXPECT_EQ(Buffer(VIDIOC_DQBUF, 0), -EAGAIN);
}

TEST_F(MockV4l2Test, FramesWithNoQueuedBufferAreLostAndTheSequenceShowsIt) {
  Start(2);
  io_.AdvanceTime(static_cast<int64_t>(1e9 / 30 * 4.5));  // frames 0..3 are due; only two buffers
  v4l2_buffer b{};
  ASSERT_EQ(Buffer(VIDIOC_DQBUF, 0, &b), 0);
  EXPECT_EQ(b.sequence, 0u);
  ASSERT_EQ(Buffer(VIDIOC_DQBUF, 0, &b), 0);
  EXPECT_EQ(b.sequence, 1u);
  EXPECT_EQ(Buffer(VIDIOC_DQBUF, 0), -EAGAIN);
  ASSERT_EQ(Buffer(VIDIOC_QBUF, 0), 0);
  ASSERT_EQ(PollOnce(100), POLLIN);
  ASSERT_EQ(Buffer(VIDIOC_DQBUF, 0, &b), 0);
  EXPECT_EQ(b.sequence, 4u);
  EXPECT_EQ(io_.frames_produced(camera_), 5u);
}

TEST_F(MockV4l2Test, StreamoffReturnsEveryBuffer) {
  Start(4);
  io_.AdvanceTime(static_cast<int64_t>(1e9));
  ASSERT_EQ(Stream(VIDIOC_STREAMOFF), 0);
  EXPECT_EQ(PollOnce(0), POLLERR);
  for (uint32_t i = 0; i < 4; ++i) EXPECT_EQ(Buffer(VIDIOC_QBUF, i), 0) << i;
  ASSERT_EQ(Stream(VIDIOC_STREAMON), 0);
  ASSERT_EQ(PollOnce(100), POLLIN);
  v4l2_buffer b{};
  ASSERT_EQ(Buffer(VIDIOC_DQBUF, 0, &b), 0);
  EXPECT_EQ(b.sequence, 0u);  // sequence numbers restart with the stream
}

TEST_F(MockV4l2Test, UnplugGivesEnodevAndPollErrors) {
  Start(4);
  io_.Unplug(camera_);
  EXPECT_EQ(PollOnce(100), POLLERR | POLLHUP);
  EXPECT_EQ(Buffer(VIDIOC_DQBUF, 0), -ENODEV);
  EXPECT_EQ(io_.Open("/dev/video0", O_RDWR), -ENOENT);
  EXPECT_EQ(io_.Close(fd_), 0);
  io_.Replug(camera_, "/dev/video3");
  EXPECT_EQ(io_.Open("/dev/video0", O_RDWR), -ENOENT);
  fd_ = io_.Open("/dev/video3", O_RDWR | O_NONBLOCK);
  ASSERT_GE(fd_, 0);
  Start(4);
  EXPECT_EQ(PollOnce(100), POLLIN);
}

TEST_F(MockV4l2Test, QueueErrorGivesEioUntilStreamoff) {
  Start(4);
  io_.InjectQueueError(camera_);
  EXPECT_EQ(PollOnce(100), POLLERR);
  EXPECT_EQ(Buffer(VIDIOC_DQBUF, 0), -EIO);
  EXPECT_EQ(Buffer(VIDIOC_DQBUF, 0), -EIO);
  ASSERT_EQ(Stream(VIDIOC_STREAMOFF), 0);
  for (uint32_t i = 0; i < 4; ++i) ASSERT_EQ(Buffer(VIDIOC_QBUF, i), 0);
  ASSERT_EQ(Stream(VIDIOC_STREAMON), 0);
  EXPECT_EQ(PollOnce(100), POLLIN);
}

TEST_F(MockV4l2Test, InjectedFrameFaults) {
  Start(8);
  io_.FlagErrorFrames(camera_, 1);
  io_.DropFrames(camera_, 0);
  io_.TruncateFrames(camera_, 1, 10);
  io_.JumpTimestamps(camera_, 0);
  io_.AdvanceTime(
      static_cast<int64_t>(1e9 / 30 * 2.5));  // frames 0 and 1 (the first comes after a period)
  v4l2_buffer b{};
  ASSERT_EQ(Buffer(VIDIOC_DQBUF, 0, &b), 0);
  EXPECT_TRUE(b.flags & V4L2_BUF_FLAG_ERROR);
  EXPECT_EQ(b.bytesused, 10u);
  const int64_t t0 = int64_t{b.timestamp.tv_sec} * 1000000 + b.timestamp.tv_usec;
  io_.DropFrames(camera_, 2);
  io_.JumpTimestamps(camera_, 500'000'000);
  io_.AdvanceTime(static_cast<int64_t>(1e9 / 30 * 3));  // frames 2, 3 (dropped), 4
  ASSERT_EQ(Buffer(VIDIOC_DQBUF, 0, &b), 0);
  EXPECT_EQ(b.sequence, 1u);
  EXPECT_FALSE(b.flags & V4L2_BUF_FLAG_ERROR);
  ASSERT_EQ(Buffer(VIDIOC_DQBUF, 0, &b), 0);
  EXPECT_EQ(b.sequence, 4u);
  const int64_t t4 = int64_t{b.timestamp.tv_sec} * 1000000 + b.timestamp.tv_usec;
  EXPECT_NEAR(static_cast<double>(t4 - t0), 4e6 / 30 + 5e5, 2);
}

TEST_F(MockV4l2Test, InjectedIoctlFailureCountsDown) {
  ASSERT_EQ(RequestBuffers(4), 0);
  io_.FailIoctl(camera_, VIDIOC_STREAMON, ENOSPC, 2);
  EXPECT_EQ(Stream(VIDIOC_STREAMON), -ENOSPC);
  EXPECT_EQ(Stream(VIDIOC_STREAMON), -ENOSPC);
  EXPECT_EQ(Stream(VIDIOC_STREAMON), 0);
}

TEST_F(MockV4l2Test, UnknownIoctlIsEnotty) {
  int dummy = 0;
  EXPECT_EQ(io_.Ioctl(fd_, VIDIOC_G_AUDIO, &dummy), -ENOTTY);
  EXPECT_EQ(io_.Ioctl(9999, VIDIOC_QUERYCAP, &dummy), -EBADF);
}

}  // namespace
}  // namespace rigcal::capture
