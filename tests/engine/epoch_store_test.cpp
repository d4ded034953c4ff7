// SPDX-License-Identifier: Apache-2.0
#include "engine/epoch_store.h"
#include "tests/testing/test_directory.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>

#include "util/log.h"

namespace rigcal::engine {
namespace {

namespace fs = std::filesystem;

class EpochStoreTest : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"store"};
  const fs::path root_ = tmp_.path();
  static std::vector<NamedBytes> Files(const std::string& content) {
    static std::string keep;
    keep = content;
    return {{"cam0.jpg", {reinterpret_cast<const std::byte*>(keep.data()), keep.size()}}};
  }
};

TEST_F(EpochStoreTest, StoresNumberedEpochsInANewSession) {
  auto store = EpochStore::Create(root_, "s1");
  ASSERT_TRUE(store.ok()) << store.error();
  EXPECT_EQ((*store)->NextEpochId(), "e0000");
  auto id = (*store)->Store(Files("a"));
  ASSERT_TRUE(id.ok()) << id.error();
  EXPECT_EQ(*id, "e0000");
  EXPECT_EQ(*(*store)->Store(Files("b")), "e0001");
  EXPECT_TRUE(fs::is_regular_file(root_ / "s1" / "e0001" / "cam0.jpg"));
  EXPECT_EQ((*store)->stored(), 2);
}

TEST_F(EpochStoreTest, ASessionIsNeverReused) {
  auto first = EpochStore::Create(root_, "s1");
  ASSERT_TRUE(first.ok());
  ASSERT_TRUE((*first)->Store(Files("a")).ok());
  auto second = EpochStore::Create(root_, "s1");
  ASSERT_TRUE(second.ok());
  EXPECT_EQ((*second)->session_name(), "s1-2");
  ASSERT_TRUE((*second)->Store(Files("b")).ok());
  EXPECT_TRUE(fs::exists(root_ / "s1" / "e0000"));
  EXPECT_TRUE(fs::exists(root_ / "s1-2" / "e0000"));
}

TEST_F(EpochStoreTest, RemovesWhatAnInterruptedRunLeft) {
  fs::create_directories(root_ / ".s0.tmp.dead");
  auto store = EpochStore::Create(root_, "s1");
  ASSERT_TRUE(store.ok());
  EXPECT_FALSE(fs::exists(root_ / ".s0.tmp.dead"));
}

TEST_F(EpochStoreTest, FullDiskStopsStoringAndResumesWhenSpaceReturns) {
  bool full = true;
  uint64_t free_bytes = 0;
  int writes = 0;
  auto writer = [&](const fs::path& parent, const std::string& name,
                    const std::vector<NamedBytes>& files) -> Status {
    ++writes;
    if (full) return MakeError("write failed: No space left on device", ENOSPC);
    return WriteDirectoryAtomically(parent, name, files);
  };
  auto store = EpochStore::Create(root_, "s1", writer, [&](const fs::path&) { return free_bytes; });
  ASSERT_TRUE(store.ok());
  auto id = (*store)->Store(Files("a"));
  ASSERT_FALSE(id.ok());
  EXPECT_NE(id.error().find("disk full"), std::string::npos) << id.error();
  EXPECT_TRUE((*store)->disk_full());
  // Still full: refused without another write attempt.
  EXPECT_FALSE((*store)->Store(Files("a")).ok());
  EXPECT_EQ(writes, 1);
  // Space comes back.
  full = false;
  free_bytes = EpochStore::kResumeMarginBytes + 1000;
  id = (*store)->Store(Files("a"));
  ASSERT_TRUE(id.ok()) << id.error();
  EXPECT_EQ(*id, "e0000");
  EXPECT_FALSE((*store)->disk_full());
}

// Issue 16, item 8: the full-disk warning repeated at every trigger (389 in
// 21 s). It is said once when the disk fills and once when space returns.
TEST_F(EpochStoreTest, AFullDiskIsLoggedOncePerChangeOfState) {
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(1000);
  Log()->sinks().push_back(sink);
  bool full = true;
  uint64_t free_bytes = 0;
  auto writer = [&](const fs::path& parent, const std::string& name,
                    const std::vector<NamedBytes>& files) -> Status {
    if (full) return MakeError("write failed: No space left on device", ENOSPC);
    return WriteDirectoryAtomically(parent, name, files);
  };
  auto store = EpochStore::Create(root_, "s1", writer, [&](const fs::path&) { return free_bytes; });
  ASSERT_TRUE(store.ok());
  for (int i = 0; i < 50; ++i) {
    const auto id = (*store)->Store(Files("a"));
    ASSERT_FALSE(id.ok());
    EXPECT_EQ(id.error_code(), ENOSPC);
  }
  full = false;
  free_bytes = EpochStore::kResumeMarginBytes + 1000;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE((*store)->Store(Files("a")).ok());
  Log()->sinks().pop_back();
  int full_lines = 0, resumed_lines = 0;
  for (const std::string& line : sink->last_formatted()) {
    full_lines += line.find("disk full") != std::string::npos;
    resumed_lines += line.find("storing resumes") != std::string::npos;
  }
  EXPECT_EQ(full_lines, 1);
  EXPECT_EQ(resumed_lines, 1);
}

TEST_F(EpochStoreTest, OtherWriteErrorsAreReportedAndDoNotAdvance) {
  auto writer = [](const fs::path&, const std::string&, const std::vector<NamedBytes>&) -> Status {
    return MakeError("s1/e0000/cam0.jpg: Input/output error", EIO);
  };
  auto store = EpochStore::Create(root_, "s1", writer);
  ASSERT_TRUE(store.ok());
  const auto id = (*store)->Store(Files("a"));
  ASSERT_FALSE(id.ok());
  EXPECT_NE(id.error().find("Input/output error"), std::string::npos);
  EXPECT_FALSE((*store)->disk_full());
  EXPECT_EQ((*store)->NextEpochId(), "e0000");
}

// Issue 29: a session folder removed while rigcald ran made every epoch
// after fail ("cannot create: No such file or directory", one warning per
// trigger) and the status still said "capturing". It is made again; while
// it cannot be (the output folder replaced by a file), storing is refused,
// `folder_missing()` says so and the log says it once.
TEST_F(EpochStoreTest, ASessionFolderRemovedWhileRunningIsMadeAgain) {
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(1000);
  Log()->sinks().push_back(sink);
  auto store = EpochStore::Create(root_ / "out", "s1");
  ASSERT_TRUE(store.ok()) << store.error();
  ASSERT_TRUE((*store)->Store(Files("a")).ok());
  ASSERT_TRUE((*store)->Store(Files("b")).ok());

  fs::remove_all(root_ / "out" / "s1");
  const auto again = (*store)->Store(Files("c"));
  ASSERT_TRUE(again.ok()) << again.error();
  EXPECT_EQ(*again, "e0002");
  EXPECT_TRUE(fs::is_regular_file(root_ / "out" / "s1" / "e0002" / "cam0.jpg"));
  EXPECT_FALSE((*store)->folder_missing());

  fs::remove_all(root_ / "out");
  { std::ofstream(root_ / "out") << "not a folder"; }
  for (int i = 0; i < 20; ++i) {
    const auto refused = (*store)->Store(Files("d"));
    ASSERT_FALSE(refused.ok());
    EXPECT_NE(refused.error().find("the session folder is gone and cannot be made again"),
              std::string::npos)
        << refused.error();
  }
  EXPECT_TRUE((*store)->folder_missing());
  EXPECT_TRUE((*store)->refusing());
  EXPECT_EQ((*store)->NextEpochId(), "e0003");

  fs::remove(root_ / "out");
  ASSERT_TRUE((*store)->Store(Files("e")).ok());
  EXPECT_FALSE((*store)->folder_missing());
  Log()->sinks().pop_back();
  int made_again = 0, cannot = 0;
  for (const std::string& line : sink->last_formatted()) {
    made_again += line.find("made again, storing goes on") != std::string::npos;
    cannot += line.find("cannot be made again") != std::string::npos;
  }
  EXPECT_EQ(made_again, 2);
  EXPECT_EQ(cannot, 1);
}

}  // namespace
}  // namespace rigcal::engine
