#pragma once
// Camera images on disk (formats.md: cam<N>.jpg | .png | .pgm) to 8-bit grey,
// strictly: a file that was cut short or damaged is rejected with one line
// naming it and what is wrong, never decoded into an image with a grey or
// black band where the rest of the picture was. The format is taken from
// the bytes, not the name.
//   JPEG: image/jpeg.h (SOI, EOI, no libjpeg warning);
//   PNG:  the signature, every chunk's length and CRC-32, IEND last;
//   PGM:  binary (P5) with all its pixel data, or ASCII (P2).
// Colour images are converted to grey (luma); samples must be 8-bit.

#include <cstdint>
#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <span>
#include <string>

#include "util/expected.h"

namespace rigcal {

// `source` names the image in messages: "<source>: cannot decode the image: ...".
Expected<cv::Mat> DecodeGreyImage(std::span<const uint8_t> bytes, const std::string& source);

// Reads and decodes a file; the messages name the path.
Expected<cv::Mat> ReadGreyImage(const std::filesystem::path& path);

}  // namespace rigcal
