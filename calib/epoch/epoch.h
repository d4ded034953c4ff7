// SPDX-License-Identifier: Apache-2.0
#pragma once
// The epoch directory of docs/formats.md: a session (one capture batch) is a
// directory of epochs; an epoch is a directory holding one image per camera
// that took part, cam<N>.jpg | cam<N>.png | cam<N>.pgm (N = camera index,
// 0-based), and optionally epoch.json ("format": "rigcal.epoch/1").
//
// Readers accept epochs of images only (the pixel size then comes from the
// caller) and reject a malformed epoch.json or a half-written epoch with one
// line naming the file and the key. Writers publish an epoch whole or not at
// all: everything is written into a hidden temporary directory that is
// renamed into place, so a reader never sees a part of an epoch.

#include <cstdint>
#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "image/image_file.h"
#include "util/expected.h"

namespace rigcal {

inline constexpr std::string_view kEpochFormat = "rigcal.epoch/1";
inline constexpr std::string_view kEpochMetadataFile = "epoch.json";

struct EpochImage {
  int index = -1;              // camera index N
  std::filesystem::path path;  // <epoch dir>/cam<N>.<ext>
  std::optional<int> width;    // from epoch.json, when given
  std::optional<int> height;
  std::optional<double> pixel_size_mm;
  std::optional<int64_t> timestamp_ns;
};

struct Epoch {
  std::string id;  // the directory name
  std::filesystem::path dir;
  bool has_metadata = false;       // epoch.json was present
  std::vector<EpochImage> images;  // sorted by camera index

  const EpochImage* FindCamera(int index) const;
};

struct Session {
  std::filesystem::path dir;
  std::vector<Epoch> epochs;  // in lexicographic order of their ids
};

// The camera index of a file name "cam<N>.jpg|png|pgm", or nullopt.
std::optional<int> CameraIndexFromFileName(std::string_view name);

// Fills the metadata of `epoch` (its images listed) from the text of its
// epoch.json, `file` (named in errors). Every image the text lists must be in
// epoch->images, otherwise the epoch is half-written.
Status ApplyEpochMetadata(const std::filesystem::path& file, const std::string& text, Epoch* epoch);

// Reads one epoch directory (the images are listed, not decoded).
Expected<Epoch> ReadEpoch(const std::filesystem::path& dir);
// Reads a session: every subdirectory whose name does not start with '.'
// (hidden names are epochs still being written) is an epoch. A session
// without any epoch is an error.
//
// With `skipped` given, an epoch that cannot be read (a malformed or
// half-written epoch.json, say) is left out and its one-line error appended
// there instead of failing the whole session: recalibrating from what a
// crashed or damaged capture left.
Expected<Session> ReadSession(const std::filesystem::path& dir,
                              std::vector<std::string>* skipped = nullptr);

// Decodes an epoch image as 8-bit grey (strictly, image/image_file.h: a cut
// short or damaged file, or one beyond `limits`, is an error), checking its
// size against epoch.json.
Expected<cv::Mat> LoadEpochImage(const EpochImage& image, const ImageLimits& limits = {});

// One image to write: encoded bytes and the file extension they are in.
struct EpochImageData {
  int index = 0;
  std::string extension;  // "jpg", "png" or "pgm"
  std::vector<unsigned char> bytes;
  int width = 0;
  int height = 0;
  std::optional<double> pixel_size_mm;
  std::optional<int64_t> timestamp_ns;
};

// The epoch.json text for `images` (cameras in the given order).
std::string FormatEpochJson(const std::string& id, const std::vector<EpochImageData>& images);

// Writes <session_dir>/<id>/ with the images and epoch.json, atomically (see
// above). Fails, changing nothing, when the epoch exists already.
Status WriteEpoch(const std::filesystem::path& session_dir, const std::string& id,
                  const std::vector<EpochImageData>& images);

}  // namespace rigcal
