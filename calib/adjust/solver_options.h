// SPDX-License-Identifier: Apache-2.0
#pragma once
// Settings shared by the least-squares solves of the initialisation and the
// adjustment: the robust loss and Ceres's convergence tolerances.
//
// The loss ρ(s) acts on the squared norm s of a residual block (Ceres's
// LossFunction), with a scale a in the residual's units (px for image
// points): the norm beyond which a residual stops counting in full (Huber and
// soft L1 grow linearly beyond a, Cauchy logarithmically). kTrivial is plain
// least squares.
//
// A solve stops (Ceres, Solver::Options) when the cost changes by less than
// function_tolerance relatively, the largest gradient component falls below
// gradient_tolerance, or the step is below parameter_tolerance relative to
// the parameters.

#include <memory>
#include <string_view>

#include "util/expected.h"

namespace ceres {
class LossFunction;
}  // namespace ceres

namespace rigcal {

enum class LossKind { kTrivial, kHuber, kSoftL1, kCauchy };
std::string_view LossKindName(LossKind kind);  // "trivial", "huber", "soft_l1", "cauchy"

// Fails unless the kind is one of LossKind's and the scale finite and
// positive; `what` names the setting in the message.
Status ValidateLoss(LossKind kind, double scale, std::string_view what);
// Fails unless every tolerance is finite, not negative and below 1.
Status ValidateTolerances(double function_tolerance, double gradient_tolerance,
                          double parameter_tolerance, std::string_view what);

// The Ceres loss function, null for kTrivial. One object serves every
// residual block of a problem made with
// Problem::Options::loss_function_ownership = DO_NOT_TAKE_OWNERSHIP, and
// must outlive it.
std::unique_ptr<ceres::LossFunction> MakeLossFunction(LossKind kind, double scale);

}  // namespace rigcal
