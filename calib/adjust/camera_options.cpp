// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/camera_options.h"

#include <sstream>

#include "calib/model/lens_models.h"

namespace rigcal {
namespace {

// Splits "N:rest" into camera N and rest; camera -1 without a colon.
Status SplitCamera(const std::string& option, const std::string& text, int num_cameras, int* camera,
                   std::string* rest) {
  *camera = -1;
  *rest = text;
  const size_t colon = text.find(':');
  if (colon == std::string::npos) return OkStatus();
  const std::string number = text.substr(0, colon);
  int value = 0;
  size_t used = 0;
  try {
    value = std::stoi(number, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (number.empty() || used != number.size()) {
    return MakeError(option + " " + text + ": '" + number + "' is not a camera number");
  }
  if (value < 0 || value >= num_cameras) {
    return MakeError(option + " " + text + ": camera " + std::to_string(value) +
                     " is not one of the " + std::to_string(num_cameras) + " cameras");
  }
  *camera = value;
  *rest = text.substr(colon + 1);
  return OkStatus();
}

LensModelId ModelOf(const CalibrateOptions& options, int camera) {
  return static_cast<size_t>(camera) < options.lens_models.size()
             ? options.lens_models[static_cast<size_t>(camera)]
             : LensModelId::kFraser;
}

std::string Names(LensModelId model) {
  std::string s;
  for (const std::string_view name : InteriorParamNames(model)) {
    if (!s.empty()) s += ' ';
    s += name;
  }
  return s;
}

}  // namespace

Status ParseLensModelChoice(const std::string& text, int num_cameras, CalibrateOptions* options) {
  int camera = -1;
  std::string name;
  if (Status s = SplitCamera("--model", text, num_cameras, &camera, &name); !s.ok()) return s;
  const auto model = ParseLensModel(name);
  if (!model) {
    return MakeError("--model " + text + ": '" + name + "' is not a lens model (" +
                     LensModelNames() + ")");
  }
  options->lens_models.resize(static_cast<size_t>(num_cameras), LensModelId::kFraser);
  for (int i = 0; i < num_cameras; ++i) {
    if (camera < 0 || camera == i) options->lens_models[static_cast<size_t>(i)] = *model;
  }
  return OkStatus();
}

Status ParseFixedInterior(const std::string& text, int num_cameras, CalibrateOptions* options) {
  int camera = -1;
  std::string list;
  if (Status s = SplitCamera("--fix", text, num_cameras, &camera, &list); !s.ok()) return s;
  AdjustmentOptions& adjustment = options->adjustment;
  std::stringstream ss(list);
  std::string name;
  while (std::getline(ss, name, ',')) {
    if (camera >= 0) {
      const LensModelId model = ModelOf(*options, camera);
      const int param = InteriorParamIndex(model, name);
      if (param < 0) {
        return MakeError("--fix " + text + ": '" + name + "' is not one of " + Names(model) +
                         (model == LensModelId::kFraser
                              ? std::string()
                              : " (camera " + std::to_string(camera) + "'s lens model " +
                                    std::string(LensModelName(model)) + ")"));
      }
      adjustment.fixed_per_camera.resize(static_cast<size_t>(num_cameras), InteriorMask{});
      adjustment.fixed_per_camera[static_cast<size_t>(camera)][static_cast<size_t>(param)] = true;
      continue;
    }
    // Every camera: the same name in each camera's own model. With one model
    // for all cameras, that is fixed_for_all.
    bool one_model = true;
    for (int i = 1; i < num_cameras; ++i) one_model &= ModelOf(*options, i) == ModelOf(*options, 0);
    if (one_model) {
      const LensModelId model = ModelOf(*options, 0);
      const int param = InteriorParamIndex(model, name);
      if (param < 0)
        return MakeError("--fix " + text + ": '" + name + "' is not one of " + Names(model));
      adjustment.fixed_for_all[static_cast<size_t>(param)] = true;
      continue;
    }
    adjustment.fixed_per_camera.resize(static_cast<size_t>(num_cameras), InteriorMask{});
    for (int i = 0; i < num_cameras; ++i) {
      const LensModelId model = ModelOf(*options, i);
      const int param = InteriorParamIndex(model, name);
      if (param < 0) {
        return MakeError("--fix " + text + ": camera " + std::to_string(i) + "'s lens model " +
                         std::string(LensModelName(model)) + " has no '" + name + "' (" +
                         Names(model) + ")");
      }
      adjustment.fixed_per_camera[static_cast<size_t>(i)][static_cast<size_t>(param)] = true;
    }
  }
  return OkStatus();
}

}  // namespace rigcal
