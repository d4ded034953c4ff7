// SPDX-License-Identifier: Apache-2.0
#include "engine/worker_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

namespace rigcal::engine {
namespace {

TEST(WorkerPool, RunsEveryJobAndWaits) {
  WorkerPool pool(3);
  EXPECT_EQ(pool.size(), 3u);
  std::atomic<int> sum{0};
  for (int i = 1; i <= 100; ++i) pool.Submit([&sum, i] { sum += i; });
  pool.Wait();
  EXPECT_EQ(sum.load(), 5050);
}

TEST(WorkerPool, SpreadsJobsOverThreads) {
  WorkerPool pool(2);
  std::mutex m;
  std::set<std::thread::id> ids;
  std::atomic<int> started{0};
  for (int i = 0; i < 2; ++i) {
    pool.Submit([&] {
      ++started;
      while (started.load() < 2) std::this_thread::yield();  // both must run at once
      std::lock_guard lock(m);
      ids.insert(std::this_thread::get_id());
    });
  }
  pool.Wait();
  EXPECT_EQ(ids.size(), 2u);
}

TEST(WorkerPool, AThrowingJobDoesNotStopThePool) {
  WorkerPool pool(1);
  std::atomic<int> done{0};
  pool.Submit([] { throw std::runtime_error("bad frame"); });
  pool.Submit([&] { ++done; });
  pool.Wait();
  EXPECT_EQ(done.load(), 1);
}

TEST(WorkerPool, DestructorFinishesQueuedJobs) {
  std::atomic<int> done{0};
  {
    WorkerPool pool(1);
    for (int i = 0; i < 10; ++i) pool.Submit([&] { ++done; });
  }
  EXPECT_EQ(done.load(), 10);
}

}  // namespace
}  // namespace rigcal::engine
