// SPDX-License-Identifier: Apache-2.0
#pragma once
// A fresh, empty directory for one test under the system's temporary
// directory, removed with the object. Names are short, so that a control
// socket inside fits sun_path's 108 bytes, and unique per process and per
// object: <tmp>/rigcal_<prefix>_<pid>_<n>.

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

namespace rigcal::testing {

class TestDirectory {
 public:
  explicit TestDirectory(std::string_view prefix)
      : path_(std::filesystem::temp_directory_path() /
              ("rigcal_" + std::string(prefix) + "_" + std::to_string(::getpid()) + "_" +
               std::to_string(Next()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TestDirectory() {
    std::error_code ignored;  // a test that failed may have left it half-removed
    std::filesystem::remove_all(path_, ignored);
  }
  TestDirectory(const TestDirectory&) = delete;
  TestDirectory& operator=(const TestDirectory&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  static int Next() {
    static std::atomic<int> count{0};
    return ++count;
  }
  std::filesystem::path path_;
};

}  // namespace rigcal::testing
