#pragma once
// The input of `rigcal calibrate`: epoch sessions (formats.md) turned into
// CalibrationData. Each session is a batch; any camera may be missing from
// any epoch. The image points of an epoch image come from an ImagePointSource:
//  - StoredDetections: the detections the daemon wrote into epoch.json;
//  - DecodingSource: a decoder run on the image on the fly (a callback, so
//    this layer does not depend on the decoder);
//  - ChessboardSource: OpenCV's chessboard corners for a planar board.
//
// Pixel size: epoch.json's pixel_size_mm, else the command line's, else 1
// (image-plane "mm" are then pixels, with a warning).

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calib/adjust/observations.h"
#include "calib/board/board.h"
#include "calib/epoch/epoch.h"
#include "util/expected.h"

namespace rigcal {

// What a source gives for one image: its labelled points and, when it knows
// them, the image size.
struct SourcedPoints {
  std::vector<ImagePoint> points;
  std::optional<int> width, height;
};

class ImagePointSource {
 public:
  virtual ~ImagePointSource() = default;
  // Errors name the image (the caller adds nothing but the context).
  virtual Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) = 0;
};

// epoch.json "cameras"[i]."detections": the per-image object of the
// Detections JSON of formats.md ({"markers": [{"code", "kind", "col",
// "row"}, ...], ...}); or a top-level "detections" object in the
// rigcal.detections/1 format whose "images"[j]."image" ends in the camera's
// file name. Unlabelled and rejected markers are not used.
class StoredDetections : public ImagePointSource {
 public:
  Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) override;
};

// Decodes the image (LoadEpochImage) and hands it to `decode`.
using DecodeFn = std::function<Expected<std::vector<ImagePoint>>(const cv::Mat& gray,
                                                                 const std::string& image_name)>;
class DecodingSource : public ImagePointSource {
 public:
  explicit DecodingSource(DecodeFn decode) : decode_(std::move(decode)) {}
  Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) override;

 private:
  DecodeFn decode_;
};

// Stored detections where an image has them, otherwise the decoder (when
// one is given): what the command line uses.
class StoredOrDecoded : public ImagePointSource {
 public:
  explicit StoredOrDecoded(DecodeFn decode) : decode_(std::move(decode)) {}
  Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) override;

 private:
  StoredDetections stored_;
  DecodeFn decode_;
};

class ChessboardSource : public ImagePointSource {
 public:
  explicit ChessboardSource(BoardSpec board) : board_(board) {}
  Expected<SourcedPoints> Points(const Epoch& epoch, const EpochImage& image) override;

 private:
  BoardSpec board_;
};

struct IngestOptions {
  std::vector<std::filesystem::path> sessions;  // one batch each
  std::optional<double> pixel_size_mm;          // from the command line
};

// Reads every session and every image's points. Fails on the first session
// that cannot be read, or image whose points cannot be had, with one line
// naming the session, epoch and camera. `control` becomes data.control.
Expected<CalibrationData> IngestSessions(const IngestOptions& options, ImagePointSource& source,
                                         std::unordered_map<uint16_t, ControlPoint> control,
                                         std::vector<std::string>* warnings);

}  // namespace rigcal
