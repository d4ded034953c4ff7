// SPDX-License-Identifier: Apache-2.0
// Camera images (JPEG, PNG, PGM; image/image_file.h): any bytes decode to a
// grey image within the limits, or give one error line; nothing is printed.
// A 4 MP limit keeps every input's memory small.

#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>

#include "image/image_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const rigcal::ImageLimits limits{4'000'000};
  const auto image = rigcal::DecodeGreyImage(std::span<const uint8_t>(data, size), "fuzz", limits);
  if (!image.ok()) {
    if (image.error().find('\n') != std::string::npos) std::abort();
    return 0;
  }
  if (image->type() != CV_8U || image->empty() ||
      static_cast<uint64_t>(image->cols) * static_cast<uint64_t>(image->rows) > limits.max_pixels) {
    std::abort();
  }
  return 0;
}
