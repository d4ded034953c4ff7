// SPDX-License-Identifier: Apache-2.0
#pragma once
// Camera images on disk (docs/formats.md: cam<N>.jpg | .png | .pgm) to 8-bit grey,
// strictly: a file that was cut short or damaged is rejected with one line
// naming it and what is wrong, never decoded into an image with a grey or
// black band where the rest of the picture was. The format is taken from
// the bytes, not the name.
//   JPEG: image/jpeg.h (SOI, EOI, no libjpeg warning);
//   PNG:  libpng with its own error callbacks (every chunk's CRC, IEND,
//         enough image data) and user limits;
//   PGM:  binary (P5) with all its pixel data, or ASCII (P2).
// Colour images are converted to grey (luma); samples must be 8-bit.
//
// Headers are not trusted: the pixel count a header declares is checked
// against ImageLimits::max_pixels before anything is decoded or allocated,
// and only regular files of a bounded size are read.

#include <cstdint>
#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <span>
#include <string>

#include "util/expected.h"

namespace rigcal {

// 100 megapixels: five times a 20 MP still camera, fifty times a 1080p
// webcam. `--max-image-pixels` raises it.
inline constexpr uint64_t kDefaultMaxImagePixels = 100'000'000;

struct ImageLimits {
  uint64_t max_pixels = kDefaultMaxImagePixels;  // width * height

  // The largest image file read: 4 bytes per allowed pixel (an ASCII PGM's
  // "255 " per sample; compressed formats are smaller) plus 1 MiB of headers.
  uint64_t max_file_bytes() const { return 4 * max_pixels + (1u << 20); }
};

// `source` names the image in messages: "<source>: cannot decode the image: ...".
Expected<cv::Mat> DecodeGreyImage(std::span<const uint8_t> bytes, const std::string& source,
                                  const ImageLimits& limits = {});

// Reads and decodes a regular file; the messages name the path.
Expected<cv::Mat> ReadGreyImage(const std::filesystem::path& path, const ImageLimits& limits = {});

}  // namespace rigcal
