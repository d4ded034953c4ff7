// SPDX-License-Identifier: Apache-2.0
// kill -9 while epochs are being written, 20 times over: only whole epochs
// are ever visible.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <random>

#include "engine/epoch_store.h"
#include "util/atomic_file.h"

namespace rigcal::engine {
namespace {

namespace fs = std::filesystem;

constexpr int kCameras = 8;
constexpr size_t kImageBytes = 256 * 1024;  // a small MJPEG frame's size

// Epoch e<k>, camera c: kImageBytes of the byte (k * 8 + c) & 0xff.
std::string ImageOf(int epoch, int cam) {
  return std::string(kImageBytes, static_cast<char>((epoch * kCameras + cam) & 0xff));
}

[[noreturn]] void WriteForever(const fs::path& root) {
  auto store = EpochStore::Create(root, "s1");
  if (!store.ok()) _exit(3);
  for (int k = 0;; ++k) {
    std::vector<std::string> images;
    for (int c = 0; c < kCameras; ++c) images.push_back(ImageOf(k, c));
    std::vector<NamedBytes> files;
    for (int c = 0; c < kCameras; ++c) {
      files.push_back({"cam" + std::to_string(c) + ".jpg",
                       {reinterpret_cast<const std::byte*>(images[c].data()), images[c].size()}});
    }
    const std::string json =
        R"({"format":"rigcal.epoch/1","id":")" + (*store)->NextEpochId() + "\"}";
    files.push_back({"epoch.json", {reinterpret_cast<const std::byte*>(json.data()), json.size()}});
    if (!(*store)->Store(files).ok()) _exit(4);
  }
}

TEST(EpochStoreCrash, KillNineTwentyTimesLeavesOnlyWholeEpochs) {
  const fs::path root = fs::temp_directory_path() / ("rigcal_crash_" + std::to_string(::getpid()));
  fs::remove_all(root);
  std::mt19937 rng(2026);
  std::uniform_int_distribution<int> delay_us(0, 30000);
  int epochs_seen = 0;
  auto count_epochs = [&root] {
    int n = 0;
    std::error_code ec;
    for (const auto& session : fs::directory_iterator(root, ec)) {
      for (const auto& epoch : fs::directory_iterator(session.path(), ec)) {
        n += !IsAtomicTemporaryName(epoch.path().filename().string());
      }
    }
    return n;
  };
  for (int run = 0; run < 20; ++run) {
    const int before = count_epochs();
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) WriteForever(root);
    // Kill it while it writes: once its first epoch is out (however slow the
    // machine), at a random moment within the next ones.
    for (int i = 0; i < 2000 && count_epochs() == before; ++i) ::usleep(5000);
    ::usleep(static_cast<useconds_t>(delay_us(rng)));
    ASSERT_EQ(::kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "writer exited by itself with " << WEXITSTATUS(status);

    // Every visible epoch of every session is whole.
    for (const auto& session : fs::directory_iterator(root)) {
      if (IsAtomicTemporaryName(session.path().filename().string())) continue;
      for (const auto& epoch : fs::directory_iterator(session.path())) {
        const std::string name = epoch.path().filename().string();
        if (IsAtomicTemporaryName(name)) continue;  // what the kill interrupted
        ASSERT_EQ(name[0], 'e') << epoch.path();
        const int k = std::stoi(name.substr(1));
        for (int c = 0; c < kCameras; ++c) {
          const auto image = ReadFile(epoch.path() / ("cam" + std::to_string(c) + ".jpg"));
          ASSERT_TRUE(image.ok()) << image.error();
          ASSERT_EQ(*image, ImageOf(k, c)) << epoch.path() << " cam" << c;
        }
        ASSERT_TRUE(fs::is_regular_file(epoch.path() / "epoch.json")) << epoch.path();
        ++epochs_seen;
      }
    }
  }
  EXPECT_GT(epochs_seen, 0);
  fs::remove_all(root);
}

}  // namespace
}  // namespace rigcal::engine
