// SPDX-License-Identifier: Apache-2.0
// Issue 16, item 8: Ceres's glog text leaked onto stderr ("Logging before
// InitGoogleLogging", 29-line residual dumps), so errors were not one line.

#include "calib/adjust/quiet_logging.h"

#include <glog/logging.h>
#include <gtest/gtest.h>

namespace rigcal {
namespace {

TEST(QuietCeresLogging, GlogWarningsAndErrorsStayOffStderr) {
  QuietCeresLogging();
  ::testing::internal::CaptureStderr();
  LOG(WARNING) << "Error in evaluating the ResidualBlock.\nThere are two possible reasons.";
  LOG(ERROR) << "Jacobian matrix is rank deficient.";
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
}

}  // namespace
}  // namespace rigcal
