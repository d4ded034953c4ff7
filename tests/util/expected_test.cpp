// SPDX-License-Identifier: Apache-2.0
// Errors as values: an error passed on with failure() keeps its code.

#include "util/expected.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <string>

namespace rigcal {
namespace {

Expected<int> Open(bool full) {
  if (full) return MakeError("data/e0001/cam3.jpg: no space left on device", ENOSPC);
  return 3;
}

Expected<std::string> Store(bool full) {
  auto fd = Open(full);
  if (!fd.ok()) return fd.failure();
  return std::to_string(*fd);
}

TEST(Expected, FailurePassesMessageAndCodeOnWhole) {
  const auto stored = Store(true);
  ASSERT_FALSE(stored.ok());
  EXPECT_EQ(stored.error(), "data/e0001/cam3.jpg: no space left on device");
  EXPECT_EQ(stored.error_code(), ENOSPC);
  const Status status = []() -> Status {
    const auto s = Store(true);
    if (!s.ok()) return s.failure();
    return OkStatus();
  }();
  EXPECT_EQ(status.error_code(), ENOSPC);
  EXPECT_EQ(*Store(false), "3");
}

TEST(Expected, OwnCodesAreNotErrnoValues) { EXPECT_LT(kErrorInvalidOptions, 0); }

}  // namespace
}  // namespace rigcal
