// SPDX-License-Identifier: Apache-2.0
#include "util/atomic_file.h"
#include "tests/testing/test_directory.h"
#include "util/atomic_directory.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace rigcal {
namespace {

namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"atomic"};
  const fs::path dir_ = tmp_.path();
};

TEST_F(AtomicFileTest, WritesAndReadsBack) {
  const fs::path path = dir_ / "a.txt";
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view("hello")).ok());
  const auto text = ReadFile(path);
  ASSERT_TRUE(text.ok()) << text.error();
  EXPECT_EQ(*text, "hello");
}

TEST_F(AtomicFileTest, ReplacesWholeAndLeavesNoTemporary) {
  const fs::path path = dir_ / "a.txt";
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view("first version")).ok());
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view("2")).ok());
  EXPECT_EQ(*ReadFile(path), "2");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST_F(AtomicFileTest, MissingDirectoryIsAnErrorNamingThePath) {
  const fs::path path = dir_ / "no" / "such" / "a.txt";
  const Status st = WriteFileAtomically(path, std::string_view("x"));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("a.txt"), std::string::npos) << st.error();
}

TEST_F(AtomicFileTest, ReadingAMissingFileNamesIt) {
  const auto text = ReadFile(dir_ / "missing.csv");
  ASSERT_FALSE(text.ok());
  EXPECT_NE(text.error().find("missing.csv"), std::string::npos);
  EXPECT_NE(text.error().find("No such file"), std::string::npos) << text.error();
}

}  // namespace
}  // namespace rigcal

namespace rigcal {
namespace {

std::span<const std::byte> Bytes(const std::string& s) {
  return {reinterpret_cast<const std::byte*>(s.data()), s.size()};
}

TEST_F(AtomicFileTest, PublishesADirectoryWhole) {
  const std::string a = "jpeg bytes", b = "{\"format\":\"rigcal.epoch/1\"}";
  ASSERT_TRUE(
      WriteDirectoryAtomically(dir_, "e0001", {{"cam0.jpg", Bytes(a)}, {"epoch.json", Bytes(b)}})
          .ok());
  EXPECT_EQ(*ReadFile(dir_ / "e0001" / "cam0.jpg"), a);
  EXPECT_EQ(*ReadFile(dir_ / "e0001" / "epoch.json"), b);
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST_F(AtomicFileTest, NeverOverwritesAPublishedDirectory) {
  const std::string first = "first", second = "second";
  ASSERT_TRUE(WriteDirectoryAtomically(dir_, "e0001", {{"cam0.jpg", Bytes(first)}}).ok());
  const Status st = WriteDirectoryAtomically(dir_, "e0001", {{"cam0.jpg", Bytes(second)}});
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("not overwriting"), std::string::npos) << st.error();
  EXPECT_EQ(*ReadFile(dir_ / "e0001" / "cam0.jpg"), first);
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST_F(AtomicFileTest, ReplacesADirectoryWholeInOneRename) {
  const std::string first = "old", second = "new";
  ASSERT_TRUE(ReplaceDirectoryAtomically(dir_, "ros",
                                         {{"cam0.yaml", Bytes(first)}, {"cam1.yaml", Bytes(first)}})
                  .ok());
  ASSERT_TRUE(ReplaceDirectoryAtomically(dir_, "ros", {{"cam0.yaml", Bytes(second)}}).ok());
  EXPECT_EQ(*ReadFile(dir_ / "ros" / "cam0.yaml"), "new");
  EXPECT_FALSE(fs::exists(dir_ / "ros" / "cam1.yaml"));
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++entries;
  EXPECT_EQ(entries, 1);  // the old one is gone, no temporary is left
  ASSERT_TRUE(WriteFileAtomically(dir_ / "plain", std::string_view("x")).ok());
  EXPECT_FALSE(ReplaceDirectoryAtomically(dir_, "plain", {{"a", Bytes(first)}}).ok());
  EXPECT_EQ(*ReadFile(dir_ / "plain"), "x");
}

TEST_F(AtomicFileTest, BadFileNameLeavesNothing) {
  const std::string a = "x";
  ASSERT_FALSE(
      WriteDirectoryAtomically(dir_, "e0002", {{"ok.jpg", Bytes(a)}, {"../evil", Bytes(a)}}).ok());
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(AtomicFileTest, StaleTemporariesAreRecognisedAndRemoved) {
  fs::create_directories(dir_ / ".e0003.tmp.12ab");
  std::ofstream(dir_ / ".field.csv.tmp.99") << "half";
  fs::create_directories(dir_ / "e0001");
  EXPECT_TRUE(IsAtomicTemporaryName(".e0003.tmp.12ab"));
  EXPECT_FALSE(IsAtomicTemporaryName("e0001"));
  EXPECT_FALSE(IsAtomicTemporaryName(".hidden"));
  EXPECT_EQ(RemoveStaleTemporaries(dir_), 2);
  EXPECT_TRUE(fs::exists(dir_ / "e0001"));
  EXPECT_FALSE(fs::exists(dir_ / ".e0003.tmp.12ab"));
}

}  // namespace
}  // namespace rigcal
