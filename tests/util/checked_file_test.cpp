// SPDX-License-Identifier: Apache-2.0
// util/checked_file.h: what an output may be written over. Nothing of
// another kind is replaced: a FIFO, a folder, an input of the same command,
// a file without the writer's mark.
#include "util/checked_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "tests/testing/test_directory.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

class CheckedFileTest : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"checked_file"};
  const fs::path dir_ = tmp_.path();
};

TEST_F(CheckedFileTest, AFifoOrAFolderIsNeverWrittenOver) {
  const fs::path fifo = dir_ / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const Status s = WriteFileAtomically(fifo, std::string_view("x"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("pipe: is a FIFO, not a regular file"), std::string::npos) << s.error();
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_FALSE(CheckWritable(fifo).ok());
  fs::create_directory(dir_ / "folder");
  const Status folder = WriteFileAtomically(dir_ / "folder", std::string_view("x"));
  ASSERT_FALSE(folder.ok());
  EXPECT_NE(folder.error().find("is a folder"), std::string::npos) << folder.error();
  EXPECT_TRUE(fs::is_directory(dir_ / "folder"));
  // A regular file, through a link or not, and nothing at all pass.
  EXPECT_TRUE(CheckReplaceable(dir_ / "new.txt").ok());
  ASSERT_TRUE(WriteFileAtomically(dir_ / "file.txt", std::string_view("a")).ok());
  fs::create_symlink(dir_ / "file.txt", dir_ / "link.txt");
  EXPECT_TRUE(CheckReplaceable(dir_ / "link.txt").ok());
}

TEST_F(CheckedFileTest, AnOutputThatIsAnInputIsRefusedHoweverItIsSpelled) {
  const fs::path field = dir_ / "field.csv";
  ASSERT_TRUE(WriteFileAtomically(field, std::string_view("x")).ok());
  fs::create_hard_link(field, dir_ / "hard.csv");
  for (const fs::path& out : {field, dir_ / "." / "field.csv", dir_ / "hard.csv"}) {
    const Status s = RefuseOutputOverInput("--out", out, {{"--field", field}});
    ASSERT_FALSE(s.ok()) << out;
    EXPECT_NE(s.error().find(" is the --field file; give another path"), std::string::npos);
  }
  EXPECT_TRUE(RefuseOutputOverInput("--out", dir_ / "result.json", {{"--field", field}}).ok());
  EXPECT_TRUE(RefuseOutputOverInput("--out", dir_ / "result.json", {{"--report", ""}}).ok());
}

TEST_F(CheckedFileTest, OnlyAFileOfTheWritersKindIsReplaced) {
  const fs::path out = dir_ / "result.json";
  EXPECT_TRUE(RefuseToReplaceForeign(out, "rigcal.calibration/1", "a rigcal result").ok());
  { std::ofstream(out) << ""; }
  EXPECT_TRUE(RefuseToReplaceForeign(out, "rigcal.calibration/1", "a rigcal result").ok());
  { std::ofstream(out) << "{\"format\": \"rigcal.calibration/1\"}"; }
  EXPECT_TRUE(RefuseToReplaceForeign(out, "rigcal.calibration/1", "a rigcal result").ok());
  { std::ofstream(out) << "my notes"; }
  const Status s = RefuseToReplaceForeign(out, "rigcal.calibration/1", "a rigcal result");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("result.json: exists and is not a rigcal result; nothing is written "
                           "over it"),
            std::string::npos)
      << s.error();
}

}  // namespace
}  // namespace rigcal
