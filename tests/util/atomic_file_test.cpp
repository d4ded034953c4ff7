#include "util/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace rigcal {
namespace {

namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("rigcal_atomic_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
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
