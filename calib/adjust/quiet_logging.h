// SPDX-License-Identifier: Apache-2.0
#pragma once
// Ceres logs through glog. Left alone, a residual that evaluates to a
// non-finite value prints a 29-line dump of the residual block, a rank
// deficient covariance an ERROR line, and an uninitialised glog prefixes
// "Logging before InitGoogleLogging()": none of it one line, none of it
// rigcal's. The adjustment reports those outcomes itself (Status, warnings),
// so glog keeps only FATAL (a broken invariant inside Ceres, which aborts).

namespace rigcal {

// Idempotent and thread-safe; the adjustment and the resection call it.
void QuietCeresLogging();

}  // namespace rigcal
