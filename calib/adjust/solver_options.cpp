// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/solver_options.h"

#include <ceres/loss_function.h>
#include <fmt/format.h>

#include <cmath>
#include <string>
#include <utility>

namespace rigcal {

std::string_view LossKindName(LossKind kind) {
  switch (kind) {
    case LossKind::kTrivial:
      return "trivial";
    case LossKind::kHuber:
      return "huber";
    case LossKind::kSoftL1:
      return "soft_l1";
    case LossKind::kCauchy:
      return "cauchy";
  }
  return "unknown";
}

Status ValidateLoss(LossKind kind, double scale, std::string_view what) {
  if (LossKindName(kind) == "unknown") {
    return MakeError(fmt::format("{}: unknown loss function {}", what, static_cast<int>(kind)));
  }
  if (!(std::isfinite(scale) && scale > 0.0)) {
    return MakeError(
        fmt::format("{}: the loss scale must be finite and positive ({})", what, scale));
  }
  return OkStatus();
}

Status ValidateTolerances(double function_tolerance, double gradient_tolerance,
                          double parameter_tolerance, std::string_view what) {
  for (const auto& [name, value] : {std::pair<const char*, double>{"function", function_tolerance},
                                    {"gradient", gradient_tolerance},
                                    {"parameter", parameter_tolerance}}) {
    if (!(std::isfinite(value) && value >= 0.0 && value < 1.0)) {
      return MakeError(
          fmt::format("{}: the {} tolerance must lie in [0, 1) ({})", what, name, value));
    }
  }
  return OkStatus();
}

std::unique_ptr<ceres::LossFunction> MakeLossFunction(LossKind kind, double scale) {
  switch (kind) {
    case LossKind::kTrivial:
      return nullptr;
    case LossKind::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case LossKind::kSoftL1:
      return std::make_unique<ceres::SoftLOneLoss>(scale);
    case LossKind::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
  }
  return nullptr;
}

}  // namespace rigcal
