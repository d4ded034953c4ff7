// SPDX-License-Identifier: Apache-2.0
#pragma once
// The input of `rigcal calibrate`: epoch sessions (docs/formats.md) turned into
// CalibrationData. Each session is a batch; any camera may be missing from
// any epoch. The image points of an epoch image come from an ImagePointSource:
//  - StoredDetections: the detections the daemon wrote into epoch.json;
//  - DecodingSource: a decoder run on the image on the fly (a callback, so
//    this layer does not depend on the decoder);
//  - ChessboardSource: OpenCV's chessboard corners for a planar board.
//
// Pixel size: epoch.json's pixel_size_mm, else the command line's, else 1
// (image-plane "mm" are then pixels, with a warning).
//
// Every image point is checked as it is read: a detection outside its image
// (or not a finite number), of a marker the field does not have, or a marker
// detected twice in one image is left out, with one warning per image naming
// it. A session given twice (by any path to the same directory) is read once,
// and an epoch whose every image repeats, detection for detection, an epoch
// of an earlier session (a copied session) is left out, with a warning: the
// same observations counted twice would shrink every σ.

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "calib/board/board.h"
#include "calib/epoch/epoch.h"
#include "calib/field/field.h"
#include "calib/observations/observations.h"
#include "image/image_file.h"
#include "util/expected.h"

namespace rigcal {

// What a source gives for one image: its labelled points and, when it knows
// them, the image size.
struct SourcedPoints {
  std::vector<ImagePoint> points;
  std::optional<int> width, height;
  // Why an image that shows markers gives no point (the labeller refused
  // them all): said as a warning naming the image. Empty otherwise.
  std::string note;
  // The coded markers the labeller refused: internal code and reason.
  std::vector<std::pair<int, std::string>> refused;
};

// The note for an image whose `found` markers the labeller refused, the
// first for `why`.
std::string NoneLabelledNote(size_t found, const std::string& why);

class ImagePointSource {
 public:
  virtual ~ImagePointSource() = default;
  // Errors name the image (the caller adds nothing but the context).
  // IngestSessions calls it for the images of an epoch from several threads
  // at once.
  virtual Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) = 0;
};

// epoch.json "cameras"[i]."detections": the per-image object of the
// Detections JSON of docs/formats.md ({"markers": [{"code", "kind", "col",
// "row"}, ...], ...}); or a top-level "detections" object in the
// rigcal.detections/1 format whose "images"[j]."image" ends in the camera's
// file name. Unlabelled and rejected markers are not used.
class StoredDetections : public ImagePointSource {
 public:
  Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) override;
};

// Decodes the image (LoadEpochImage, within `limits`) and hands it to
// `decode`, which gives the points and any note (the size is the image's).
using DecodeFn =
    std::function<Expected<SourcedPoints>(const cv::Mat& gray, const std::string& image_name)>;
class DecodingSource : public ImagePointSource {
 public:
  explicit DecodingSource(DecodeFn decode, ImageLimits limits = {})
      : decode_(std::move(decode)), limits_(limits) {}
  Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) override;

 private:
  DecodeFn decode_;
  ImageLimits limits_;
};

// Stored detections where an image has them, otherwise the decoder (when
// one is given): what the command line uses.
class StoredOrDecoded : public ImagePointSource {
 public:
  explicit StoredOrDecoded(DecodeFn decode, ImageLimits limits = {})
      : decode_(std::move(decode)), limits_(limits) {}
  Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) override;

 private:
  StoredDetections stored_;
  DecodeFn decode_;
  ImageLimits limits_;
};

class ChessboardSource : public ImagePointSource {
 public:
  explicit ChessboardSource(BoardSpec board, ImageLimits limits = {})
      : board_(board), limits_(limits) {}
  Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) override;

 private:
  BoardSpec board_;
  ImageLimits limits_;
};

struct IngestOptions {
  std::vector<std::filesystem::path> sessions;  // one batch each
  std::optional<double> pixel_size_mm;          // from the command line
  ImageLimits image_limits;                     // for images read to learn their size
  // Images of an epoch read at once: 1 reads them one by one (the daemon's
  // calibration, which leaves the other cores to the capture loop); 0 as
  // many as OpenCV's threads.
  int num_threads = 0;
  // The codes of the field (common and coded markers); points of other codes
  // are left out with a warning. Without it, the control points' codes.
  std::optional<std::unordered_set<uint16_t>> field_codes;
  // The field's coded markers by internal code. A coded marker the labeller
  // refuses in most of the images that show it (its field row is wrong, or
  // it is not where the file says) is named in one warning.
  std::unordered_map<int, uint16_t> coded_by_internal;
};

// The field's codes and its coded markers by internal code, for `options`.
void TakeCodesFrom(const Field& field, IngestOptions* options);

// Reads every session and every image's points. Fails on the first session
// that cannot be read, or image whose points cannot be had, with one line
// naming the session, epoch and camera. `control` becomes data.control.
Expected<CalibrationData> IngestSessions(const IngestOptions& options, ImagePointSource& source,
                                         std::unordered_map<uint16_t, ControlPoint> control,
                                         std::vector<std::string>* warnings);

}  // namespace rigcal
