// SPDX-License-Identifier: Apache-2.0
// epoch.json (docs/formats.md) against an epoch holding cam0.jpg, cam1.png and
// cam2.pgm: any text is metadata or one error line, and never aborts.

#include <cstdint>
#include <cstdlib>
#include <string>

#include "calib/epoch/epoch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rigcal::Epoch epoch;
  epoch.id = "e0000";
  epoch.dir = "s1/e0000";
  epoch.images = {{0, "s1/e0000/cam0.jpg", {}, {}, {}, {}},
                  {1, "s1/e0000/cam1.png", {}, {}, {}, {}},
                  {2, "s1/e0000/cam2.pgm", {}, {}, {}, {}}};
  const std::string text(reinterpret_cast<const char*>(data), size);
  const rigcal::Status s = rigcal::ApplyEpochMetadata("s1/e0000/epoch.json", text, &epoch);
  if (!s.ok() && s.error().find('\n') != std::string::npos) std::abort();
  if (s.ok()) {
    for (const rigcal::EpochImage& image : epoch.images) {
      if ((image.width && *image.width <= 0) || (image.height && *image.height <= 0) ||
          (image.pixel_size_mm && !(*image.pixel_size_mm > 0.0))) {
        std::abort();
      }
    }
  }
  return 0;
}
