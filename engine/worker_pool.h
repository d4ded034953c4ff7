// SPDX-License-Identifier: Apache-2.0
#pragma once
// A fixed set of threads working through a queue of jobs, for decoding an
// epoch's frames on every core (one frame stays on one thread).

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace rigcal::engine {

class WorkerPool {
 public:
  // threads = 0: one per core.
  explicit WorkerPool(size_t threads = 0);
  ~WorkerPool();  // finishes the queued jobs, then joins

  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Jobs must not throw; an exception that escapes one is caught and logged.
  void Submit(std::function<void()> job);
  // Blocks until every job submitted so far has finished.
  void Wait();

  size_t size() const { return threads_.size(); }

 private:
  void Run();

  std::mutex mutex_;
  std::condition_variable work_ready_;
  std::condition_variable all_done_;
  std::deque<std::function<void()>> queue_;
  size_t running_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace rigcal::engine
