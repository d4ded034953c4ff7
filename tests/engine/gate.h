// SPDX-License-Identifier: Apache-2.0
#pragma once
// A gate a test holds its decoder at: the decoder waits at it until the test
// opens it. The wait has a generous deadlock guard only, so a test that
// would hang fails instead (Wait returns false).

#include <chrono>
#include <condition_variable>
#include <mutex>

namespace rigcal::engine {

class Gate {
 public:
  void Open() {
    {
      std::lock_guard lock(mutex_);
      open_ = true;
    }
    opened_.notify_all();
  }
  bool Wait(std::chrono::seconds guard = std::chrono::seconds(600)) {
    std::unique_lock lock(mutex_);
    ++waiting_;
    waiters_.notify_all();
    return opened_.wait_for(lock, guard, [this] { return open_; });
  }
  // Blocks until `count` waits have begun (guarded like Wait).
  bool WaitForWaiters(int count, std::chrono::seconds guard = std::chrono::seconds(600)) {
    std::unique_lock lock(mutex_);
    return waiters_.wait_for(lock, guard, [&] { return waiting_ >= count; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable opened_, waiters_;
  bool open_ = false;
  int waiting_ = 0;
};

}  // namespace rigcal::engine
