// SPDX-License-Identifier: Apache-2.0
// Round trips of every export through its consumer's own reader:
// cv::FileStorage (opencv), yaml-cpp (ros, kalibr), nlohmann (colmap) and
// python3-mrcal (mrcal). What they read must project points over the whole
// image as rigcal does (cv::projectPoints, mrcal.project), within the fit's
// stated error and 0.05 px RMS on the default ring, and map points from the
// master's frame into each camera as rigcal does, to 1e-6 mm.

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "calib/export/export.h"
#include "tests/calib/export/consumer_readers.h"
#include "tests/calib/export/export_test_support.h"
#include "tests/testing/test_directory.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using testing::TestDirectory;

using testing::CameraErrors;
using testing::CameraOf;
using testing::ConsumerCamera;
using testing::Measure;
using testing::ReadColmap;
using testing::ReadKalibr;
using testing::ReadOpenCv;
using testing::ReadRos;

// The round trip holds: every camera read back, each within its stated fit
// error and 0.05 px RMS, and mapping to 1e-6 mm.
::testing::AssertionResult RoundTripHolds(const CalibrationResult& result, const ExportRig& rig,
                                          const std::vector<ConsumerCamera>& consumer,
                                          const std::vector<CameraErrors>& errors) {
  if (consumer.size() != result.cameras.size() || errors.size() != consumer.size()) {
    return ::testing::AssertionFailure()
           << "read " << consumer.size() << " cameras of " << result.cameras.size();
  }
  for (size_t i = 0; i < consumer.size(); ++i) {
    const ConsumerCamera& c = consumer[i];
    const ResultCamera& camera = CameraOf(result, c.index);
    if (c.width != camera.geometry.width || c.height != camera.geometry.height) {
      return ::testing::AssertionFailure() << "cam" << c.index << ": image size";
    }
    const double stated = rig.cameras[i].fit.max_px;
    if (c.stated_max_px >= 0 && std::abs(c.stated_max_px - stated) > 1e-9) {
      return ::testing::AssertionFailure()
             << "cam" << c.index << ": states fit max " << c.stated_max_px << ", fit " << stated;
    }
    // The probes lie between the check grid's nodes: allow 1e-4 px over its
    // max. Beside the shear b2 no pinhole model holds (|b2| (H-1)/2 px), 5 and
    // 8 coefficients reach 0.05 px on the default ring; 4 (Kalibr, COLMAP)
    // lack k3 as well.
    const double shear = std::abs(camera.interior[kB2]) * 0.5 * (camera.geometry.height - 1);
    const double budget =
        rig.cameras[i].fit.camera.model == DistortionModel::kRadTan4 ? 0.15 : 0.05 + shear;
    if (errors[i].max_px > stated + 1e-4 || errors[i].max_px > budget) {
      return ::testing::AssertionFailure() << "cam" << c.index << ": projection off by "
                                           << errors[i].max_px << " px (fit max " << stated << ")";
    }
    // Over the whole image every format's model agrees with rigcal's to 0.05
    // px RMS on the default ring; the maximum, in the corners, is the stated
    // fit maximum (a warning above 0.1 px).
    if (errors[i].rms_px > 0.05) {
      return ::testing::AssertionFailure()
             << "cam" << c.index << ": projection off by " << errors[i].rms_px << " px RMS";
    }
    if (errors[i].max_mm > 1e-6) {
      return ::testing::AssertionFailure()
             << "cam" << c.index << ": maps master points off by " << errors[i].max_mm << " mm";
    }
  }
  return ::testing::AssertionSuccess();
}

// mrcal reads its own files: tests/calib/export/mrcal_probe.py loads each
// cam<i>.cameramodel with mrcal.cameramodel and returns mrcal.project of the
// probes and mrcal.transform_point_rt of the master probes.
bool HaveMrcal() {
  return std::system(
             (std::string(RIGCAL_SYSTEM_PYTHON) + " -c 'import mrcal' 2>/dev/null").c_str()) == 0;
}

std::vector<CameraErrors> MeasureThroughMrcal(const CalibrationResult& result, const fs::path& dir,
                                              const fs::path& work) {
  nlohmann::json request;
  request["master_points"] = nlohmann::json::array();
  const std::vector<Eigen::Vector3d> master_points = testing::MasterProbes();
  for (const Eigen::Vector3d& p : master_points)
    request["master_points"].push_back({p.x(), p.y(), p.z()});
  std::vector<testing::ProjectionProbes> probes;
  for (const ResultCamera& camera : result.cameras) {
    probes.push_back(testing::MakeProjectionProbes(camera));
    nlohmann::json points = nlohmann::json::array();
    for (const Eigen::Vector3d& p : probes.back().points_cv)
      points.push_back({p.x(), p.y(), p.z()});
    request["cameras"].push_back(
        {{"model", (dir / fmt::format("cam{}.cameramodel", camera.index)).string()},
         {"points", points}});
  }
  EXPECT_TRUE(WriteFileAtomically(work / "request.json", request.dump()).ok());
  const std::string command = fmt::format(
      "{} {}/tests/calib/export/mrcal_probe.py {} {}", RIGCAL_SYSTEM_PYTHON, RIGCAL_SOURCE_DIR,
      (work / "request.json").string(), (work / "reply.json").string());
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream in(work / "reply.json");
  const nlohmann::json reply = nlohmann::json::parse(in);
  std::vector<CameraErrors> errors;
  for (size_t i = 0; i < result.cameras.size(); ++i) {
    const nlohmann::json& cam = reply.at("cameras").at(i);
    EXPECT_EQ(cam.at("lensmodel"), "LENSMODEL_OPENCV8");
    EXPECT_EQ(cam.at("imagersize"), (std::vector<int>{result.cameras[i].geometry.width,
                                                      result.cameras[i].geometry.height}));
    CameraErrors e;
    const auto& pixels = cam.at("pixels");
    EXPECT_EQ(pixels.size(), probes[i].pixels.size());
    for (size_t k = 0; k < pixels.size(); ++k) {
      const double d = std::hypot(pixels[k][0].get<double>() - probes[i].pixels[k].x(),
                                  pixels[k][1].get<double>() - probes[i].pixels[k].y());
      e.max_px = std::max(e.max_px, d);
      e.rms_px += d * d;
    }
    if (!pixels.empty()) e.rms_px = std::sqrt(e.rms_px / static_cast<double>(pixels.size()));
    const auto& mapped = cam.at("mapped");
    for (size_t k = 0; k < master_points.size(); ++k) {
      const Eigen::Vector3d m(mapped[k][0], mapped[k][1], mapped[k][2]);
      e.max_mm = std::max(
          e.max_mm, (m - testing::RigcalCamFromMaster(result.cameras[i], master_points[k])).norm());
    }
    errors.push_back(e);
  }
  return errors;
}

// The default ring's fits, once per model: fitting is the slow part (most of
// all under ASan), and every test of a model needs the same one.
const ExportRig& DefaultRingRig(DistortionModel model) {
  static std::map<DistortionModel, ExportRig> rigs;
  auto it = rigs.find(model);
  if (it == rigs.end()) {
    auto rig = MakeExportRig(testing::DefaultRingResult(), model);
    if (!rig.ok()) throw std::runtime_error(rig.error());
    it = rigs.emplace(model, std::move(*rig)).first;
  }
  return it->second;
}

class ExportRoundTrip : public ::testing::Test {
 protected:
  ExportRoundTrip() : result_(testing::DefaultRingResult()) {}

  // The export as ExportCalibration writes it, from the cached fits (the
  // frames from result_, which a test may change).
  ExportRig Export(ExportFormat format, const fs::path& out, bool rational = false) {
    ExportOptions options;
    options.format = format;
    options.opencv_rational = rational;
    ExportRig rig = DefaultRingRig(ExportDistortionModel(options));
    rig.master = result_.master;
    for (ExportCamera& camera : rig.cameras) {
      const ResultCamera& c = CameraOf(result_, camera.index);
      camera.cam_from_master = CvCamFromCvMaster(Rigid3d{c.r, c.t_mm});
    }
    auto files = FormatExport(rig, format);
    EXPECT_TRUE(files.ok()) << files.error();
    EXPECT_TRUE(WriteExport(out, format, *files).ok());
    return rig;
  }

  static void PrintFits(std::string_view label, const ExportRig& rig,
                        const std::vector<CameraErrors>& errors) {
    for (size_t i = 0; i < rig.cameras.size(); ++i) {
      std::cout << fmt::format(
          "{} cam{}: fit RMS {:.4f} px, max {:.4f} px; read back: RMS {:.4f} px, max {:.4f} "
          "px, {:.1e} mm\n",
          label, rig.cameras[i].index, rig.cameras[i].fit.rms_px, rig.cameras[i].fit.max_px,
          errors[i].rms_px, errors[i].max_px, errors[i].max_mm);
    }
  }

  CalibrationResult result_;
  TestDirectory dir_{"export"};
};

TEST_F(ExportRoundTrip, ExportCalibrationWritesWhatItsPartsDo) {
  ExportOptions options;
  options.format = ExportFormat::kKalibr;
  const auto rig = ExportCalibration(result_, options, dir_.path() / "whole.yaml");
  ASSERT_TRUE(rig.ok()) << rig.error();
  Export(ExportFormat::kKalibr, dir_.path() / "parts.yaml");
  EXPECT_EQ(*ReadFile(dir_.path() / "whole.yaml"), *ReadFile(dir_.path() / "parts.yaml"));
}

TEST_F(ExportRoundTrip, OpenCvThroughFileStorage) {
  for (const bool rational : {false, true}) {
    const fs::path path = dir_.path() / (rational ? "rational.yaml" : "opencv.yaml");
    const ExportRig rig = Export(ExportFormat::kOpenCv, path, rational);
    const auto consumer = ReadOpenCv(path);
    for (const ConsumerCamera& c : consumer) EXPECT_EQ(c.distortion.size(), rational ? 8u : 5u);
    const auto errors = Measure(result_, consumer);
    PrintFits(rational ? "opencv rational" : "opencv", rig, errors);
    EXPECT_TRUE(RoundTripHolds(result_, rig, consumer, errors));
  }
}

TEST_F(ExportRoundTrip, RosThroughYamlCpp) {
  const ExportRig rig = Export(ExportFormat::kRos, dir_.path() / "ros");
  const auto consumer = ReadRos(dir_.path() / "ros");
  const auto errors = Measure(result_, consumer);
  PrintFits("ros", rig, errors);
  EXPECT_TRUE(RoundTripHolds(result_, rig, consumer, errors));
}

TEST_F(ExportRoundTrip, KalibrThroughYamlCpp) {
  const ExportRig rig = Export(ExportFormat::kKalibr, dir_.path());  // a folder: camchain.yaml
  const auto consumer = ReadKalibr(dir_.path() / "camchain.yaml", result_.master);
  const auto errors = Measure(result_, consumer);
  PrintFits("kalibr", rig, errors);
  EXPECT_TRUE(RoundTripHolds(result_, rig, consumer, errors));
}

// Kalibr's cam_overlaps (issue 32): on the ring each camera's view overlaps
// its two neighbours' only; a camera turned to face another way overlaps none.
TEST_F(ExportRoundTrip, KalibrCamOverlapsAreTheRingNeighbours) {
  const auto rig = MakeExportRig(result_, DistortionModel::kPlumbBob5, {}, ExportFormat::kKalibr);
  ASSERT_TRUE(rig.ok()) << rig.error();
  const int m = static_cast<int>(rig->cameras.size());
  ASSERT_GE(m, 4);
  for (const ExportCamera& camera : rig->cameras) {
    const int i = camera.index;
    EXPECT_EQ(camera.overlaps, (std::vector<int>{std::min((i + m - 1) % m, (i + 1) % m),
                                                 std::max((i + m - 1) % m, (i + 1) % m)}))
        << "cam" << i;
  }
  const auto files = FormatExport(*rig, ExportFormat::kKalibr);
  ASSERT_TRUE(files.ok());
  EXPECT_NE(files->front().text.find("  cam_overlaps: [1, " + std::to_string(m - 1) + "]\n"),
            std::string::npos)
      << files->front().text;
  // Camera 2 pitched by 90°, to the ceiling or the floor: no other camera of
  // the ring sees what it does.
  CalibrationResult up = result_;
  for (ResultCamera& c : up.cameras) {
    if (c.index != 2) continue;
    c.r = c.r * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  }
  const auto turned = MakeExportRig(up, DistortionModel::kPlumbBob5, {}, ExportFormat::kKalibr);
  ASSERT_TRUE(turned.ok()) << turned.error();
  for (const ExportCamera& camera : turned->cameras) {
    if (camera.index == 2) {
      EXPECT_TRUE(camera.overlaps.empty()) << camera.overlaps.size();
    } else {
      EXPECT_EQ(std::count(camera.overlaps.begin(), camera.overlaps.end(), 2), 0) << camera.index;
    }
  }
}

TEST_F(ExportRoundTrip, KalibrChainWithAnotherMaster) {
  // A master other than cam0: the chain still starts at cam0.
  const Rigid3d master_from_old_master =
      Rigid3d{result_.cameras[3].r, result_.cameras[3].t_mm}.Inverse();
  for (ResultCamera& c : result_.cameras) {
    const Rigid3d m = master_from_old_master * Rigid3d{c.r, c.t_mm};
    c.r = m.rotation, c.t_mm = m.translation;
  }
  result_.master = 3;
  const ExportRig rig = Export(ExportFormat::kKalibr, dir_.path() / "camchain.yaml");
  const auto consumer = ReadKalibr(dir_.path() / "camchain.yaml", result_.master);
  EXPECT_TRUE(RoundTripHolds(result_, rig, consumer, Measure(result_, consumer)));
}

TEST_F(ExportRoundTrip, ColmapThroughNlohmann) {
  const ExportRig rig = Export(ExportFormat::kColmap, dir_.path() / "rig_config.json");
  const auto consumer = ReadColmap(dir_.path() / "rig_config.json", result_);
  const auto errors = Measure(result_, consumer);
  PrintFits("colmap", rig, errors);
  EXPECT_TRUE(RoundTripHolds(result_, rig, consumer, errors));
}

TEST_F(ExportRoundTrip, MrcalThroughPython3Mrcal) {
  if (!HaveMrcal())
    GTEST_SKIP() << RIGCAL_SYSTEM_PYTHON << " has no mrcal (apt-get install python3-mrcal)";
  const ExportRig rig = Export(ExportFormat::kMrcal, dir_.path() / "mrcal");
  const auto errors = MeasureThroughMrcal(result_, dir_.path() / "mrcal", dir_.path());
  PrintFits("mrcal", rig, errors);
  std::vector<ConsumerCamera> read;  // sizes were checked against the reply
  for (const ResultCamera& c : result_.cameras) {
    read.push_back({.index = c.index, .width = c.geometry.width, .height = c.geometry.height});
  }
  EXPECT_TRUE(RoundTripHolds(result_, rig, read, errors));
}

// Each test-only variant gets one convention wrong; the round trip must fail.
TEST_F(ExportRoundTrip, WrongFrameConventionIsDetected) {
  const ExportRig* rig = &DefaultRingRig(DistortionModel::kPlumbBob5);
  // The slaves' R, t without the axis flip F: R = R_iᵀ, t = -R_iᵀ T_i.
  ExportRig wrong = *rig;
  for (ExportCamera& camera : wrong.cameras) {
    const ResultCamera& c = CameraOf(result_, camera.index);
    camera.cam_from_master = Rigid3d{c.r, c.t_mm}.Inverse();
  }
  const fs::path path = dir_.path() / "wrong.yaml";
  ASSERT_TRUE(
      WriteExport(path, ExportFormat::kOpenCv, *FormatExport(wrong, ExportFormat::kOpenCv)).ok());
  const auto consumer = ReadOpenCv(path);
  const auto errors = Measure(result_, consumer);
  EXPECT_FALSE(RoundTripHolds(result_, wrong, consumer, errors));
  double worst = 0;
  for (const CameraErrors& e : errors) worst = std::max(worst, e.max_mm);
  EXPECT_GT(worst, 100.0);  // metres off, not rounding
  // The right conventions, written the same way, pass.
  ASSERT_TRUE(
      WriteExport(path, ExportFormat::kOpenCv, *FormatExport(*rig, ExportFormat::kOpenCv)).ok());
  const auto right = ReadOpenCv(path);
  EXPECT_TRUE(RoundTripHolds(result_, *rig, right, Measure(result_, right)));
}

TEST_F(ExportRoundTrip, WrongPixelOriginIsDetected) {
  // COLMAP's principal point without its +0.5: off by half a pixel.
  const ExportRig* rig = &DefaultRingRig(DistortionModel::kRadTan4);
  ExportRig wrong = *rig;
  for (ExportCamera& camera : wrong.cameras) {
    camera.fit.camera.params[kCx] -= 0.5;
    camera.fit.camera.params[kCy] -= 0.5;
  }
  const fs::path path = dir_.path() / "rig_config.json";
  ASSERT_TRUE(
      WriteExport(path, ExportFormat::kColmap, *FormatExport(wrong, ExportFormat::kColmap)).ok());
  const auto consumer = ReadColmap(path, result_);
  const auto errors = Measure(result_, consumer);
  EXPECT_FALSE(RoundTripHolds(result_, wrong, consumer, errors));
  for (const CameraErrors& e : errors) EXPECT_GT(e.max_px, 0.5);
}

TEST_F(ExportRoundTrip, WrongKalibrChainDirectionIsDetected) {
  const ExportRig* rig = &DefaultRingRig(DistortionModel::kRadTan4);
  // T_cn_cnm1 written as camera i -> camera i-1: the inverse chain.
  ExportRig wrong = *rig;
  for (ExportCamera& camera : wrong.cameras)
    camera.cam_from_master = camera.cam_from_master.Inverse();
  const fs::path path = dir_.path() / "camchain.yaml";
  ASSERT_TRUE(
      WriteExport(path, ExportFormat::kKalibr, *FormatExport(wrong, ExportFormat::kKalibr)).ok());
  const auto consumer = ReadKalibr(path, result_.master);
  EXPECT_FALSE(RoundTripHolds(result_, wrong, consumer, Measure(result_, consumer)));
}

TEST(ExportWrite, AFolderIsReplacedWholeOnlyWhenItHoldsAnExport) {
  TestDirectory dir("export_write");
  const auto files = FormatExport(DefaultRingRig(DistortionModel::kPlumbBob5), ExportFormat::kRos);
  ASSERT_TRUE(files.ok());
  ASSERT_TRUE(WriteExport(dir.path() / "ros", ExportFormat::kRos, *files).ok());
  // Another run replaces it, leaving no temporary behind.
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "ros" / "cam9.yaml", "from an earlier rig").ok());
  ASSERT_TRUE(WriteExport(dir.path() / "ros/", ExportFormat::kRos, *files).ok());
  EXPECT_FALSE(fs::exists(dir.path() / "ros" / "cam9.yaml"));
  EXPECT_TRUE(fs::exists(dir.path() / "ros" / "extrinsics.yaml"));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) {
    EXPECT_FALSE(IsAtomicTemporaryName(e.path().filename().string())) << e.path();
    ++entries;
  }
  EXPECT_EQ(entries, 1);
  // A folder with anything else in it is left alone.
  fs::create_directories(dir.path() / "mine");
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "mine" / "notes.txt", "keep").ok());
  const auto refused = WriteExport(dir.path() / "mine", ExportFormat::kRos, *files);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("notes.txt"), std::string::npos) << refused.error();
  EXPECT_TRUE(fs::exists(dir.path() / "mine" / "notes.txt"));
  EXPECT_FALSE(fs::exists(dir.path() / "mine" / "cam0.yaml"));
}

TEST(ExportFormats, ParseNamesAndLists) {
  EXPECT_EQ(*ParseExportFormat("kalibr"), ExportFormat::kKalibr);
  EXPECT_FALSE(ParseExportFormat("matlab").ok());
  const auto list = ParseExportFormatList("opencv, kalibr,opencv");
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(*list, (std::vector<ExportFormat>{ExportFormat::kOpenCv, ExportFormat::kKalibr}));
  EXPECT_TRUE(ParseExportFormatList("")->empty());
  const auto bad = ParseExportFormatList("opencv, colmpa");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("'colmpa'"), std::string::npos);
  EXPECT_FALSE(ParseExportFormatList("opencv,,kalibr").ok());
}

}  // namespace
}  // namespace rigcal
