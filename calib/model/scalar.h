// SPDX-License-Identifier: Apache-2.0
#pragma once
// Helpers that let the model code run on double and on ceres::Jet alike.

#include <ceres/jet.h>

#include <cmath>

namespace rigcal {

// The value part of a scalar: itself for double, `.a` for a Jet.
inline double ScalarValue(double v) { return v; }
template <typename T, int N>
double ScalarValue(const ceres::Jet<T, N>& v) {
  return ScalarValue(v.a);
}

}  // namespace rigcal
