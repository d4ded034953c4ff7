// SPDX-License-Identifier: Apache-2.0
// rigcal calibrate on input that is wrong in ways users meet (issue 16):
// gross stored detections, data given twice, degenerate solves, a missing
// pixel pitch, an unwritable --out. Each is caught before it can shrink or
// wreck a result that then reports success.

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "calib/field/field.h"
#include "calib/result/result.h"
#include "tests/calib/adjust/sim_data.h"
#include "tests/calib/adjust/sim_session.h"
#include "tools/rigcal/command.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class CalibrateBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(RIGCAL_BINARY_DIR) / "test_tmp" /
           ("bad_input_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto scene = MakeSyntheticScene(testing::SmallSceneOptions(5, /*batches=*/1, 3));
    ASSERT_TRUE(scene.ok()) << scene.error();
    scene_ = std::move(*scene);
    observations_ = NoisyObservations(scene_, 0.1, 11);
    ASSERT_TRUE(WriteFieldFile(dir_ / "field.csv", scene_.field.surveyed).ok());
    testing::WriteSimSession(scene_, observations_, 0, dir_ / "s1");
  }

  int Run(std::vector<std::string> args, const fs::path& out = {}) {
    out_.str("");
    err_.str("");
    args.insert(args.begin(), {"calibrate", "--field", (dir_ / "field.csv").string()});
    args.insert(args.end(),
                {"--no-batches", "--out", (out.empty() ? dir_ / "result.json" : out).string()});
    // Issue 16, item 8: everything is said through rigcal's own one-line
    // messages; nothing of glog, Ceres or OpenCV reaches the process's stderr.
    ::testing::internal::CaptureStderr();
    const int code = cli::RunRigcal(args, {out_, err_});
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
    return code;
  }

  static json ReadJson(const fs::path& path) {
    std::ifstream in(path);
    return json::parse(in);
  }
  static void WriteJson(const fs::path& path, const json& doc) {
    std::ofstream(path) << doc.dump();
  }
  // The entries of doc["cameras"] whose detections hold at least `n`
  // control points ("common" markers), in order: not every camera sees the
  // field from every station.
  static std::vector<size_t> ImagesSeeing(const json& doc, size_t n) {
    std::vector<size_t> found;
    for (size_t i = 0; i < doc["cameras"].size(); ++i) {
      size_t common = 0;
      for (const json& m : doc["cameras"][i]["detections"]["markers"])
        common += m["kind"] == "common";
      if (common >= n) found.push_back(i);
    }
    return found;
  }

  CalibrationResult Result() {
    auto result = ReadCalibrationResult(dir_ / "result.json");
    EXPECT_TRUE(result.ok()) << result.error();
    return result.ok() ? *result : CalibrationResult{};
  }

  fs::path dir_;
  SyntheticScene scene_;
  Observations observations_;
  std::ostringstream out_, err_;
};

// Issue 16, item 1: one stored detection at col = -1e6 gave exit 0 with a
// camera RMS of 58 000 px and no standard deviations.
TEST_F(CalibrateBadInput, AGrossStoredDetectionIsLeftOutWithAWarningNamingTheImage) {
  const fs::path epoch_json = dir_ / "s1" / "e0001" / "epoch.json";
  json doc = ReadJson(epoch_json);
  const std::vector<size_t> seeing = ImagesSeeing(doc, 6);
  ASSERT_FALSE(seeing.empty()) << "no image of " << epoch_json << " sees the field";
  json& image = doc["cameras"][seeing.front()];
  const int camera = image["index"];
  json& marker = image["detections"]["markers"][0];
  const std::string code = marker["code"];
  marker["col"] = -1e6;
  // And one of a marker the field does not have.
  image["detections"]["markers"].push_back(
      {{"code", "FFFF"}, {"kind", "common"}, {"col", 10.0}, {"row", 10.0}});
  WriteJson(epoch_json, doc);

  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 0) << err_.str();
  EXPECT_NE(out_.str().find(fmt::format("warning: s1/e0001/cam{}: 2 of", camera)),
            std::string::npos)
      << out_.str();
  EXPECT_NE(out_.str().find("the first: marker " + code + " at (-1e+06, "), std::string::npos)
      << out_.str();
  const CalibrationResult result = Result();
  ASSERT_EQ(result.cameras.size(), 8u);
  EXPECT_LT(result.cameras[static_cast<size_t>(camera)].rms_xy_px, 0.3);
  EXPECT_NEAR(result.adjustment.sigma0_px, 0.1, 0.02);
  EXPECT_GT(result.cameras[static_cast<size_t>(camera)].interior_sigma[kF], 0.0);
}

// Issue 29, item 7: a survey coordinate typo of metres made the labeller
// refuse every label of the images that showed that marker, and calibrate
// went on without a word. An image whose markers were all refused is named
// with the labeller's reason, and a coded marker refused against its field
// point in most images that show it is named once; one refused as a misread
// (another reason) is not blamed on the field.
TEST_F(CalibrateBadInput, ImagesAndMarkersTheLabellerRefusedAreNamed) {
  const FieldMarker* coded = nullptr;
  const FieldMarker* other = nullptr;
  for (const FieldMarker& m : scene_.field.surveyed.markers) {
    if (m.kind != MarkerKind::kCoded || m.internal < 0) continue;
    (coded == nullptr ? coded : other) = &m;
    if (other != nullptr) break;
  }
  ASSERT_NE(other, nullptr);
  const std::string code = FormatExternalCode(coded->code);
  // The marker is labelled nowhere.
  for (const auto& entry : fs::directory_iterator(dir_ / "s1")) {
    json doc = ReadJson(entry.path() / "epoch.json");
    for (json& cam : doc["cameras"]) {
      json& markers = cam["detections"]["markers"];
      json kept = json::array();
      for (const json& m : markers) {
        if (m["code"] != code) kept.push_back(m);
      }
      markers = kept;
    }
    WriteJson(entry.path() / "epoch.json", doc);
  }
  const fs::path epoch_json = dir_ / "s1" / "e0001" / "epoch.json";
  json doc = ReadJson(epoch_json);
  const std::vector<size_t> seeing = ImagesSeeing(doc, 6);
  ASSERT_GE(seeing.size(), 3u);
  auto refuse = [&](size_t image, int internal, const std::string& why) {
    doc["cameras"][image]["detections"]["rejected"].push_back(
        {{"kind", "coded"}, {"internal", internal}, {"col", 100.0}, {"row", 100.0}, {"why", why}});
  };
  const std::string against_field = "disagrees with the resection on 20 other labelled markers";
  json& emptied = doc["cameras"][seeing[0]];
  const int emptied_camera = emptied["index"];
  const size_t found = emptied["detections"]["markers"].size();
  emptied["detections"]["markers"] = json::array();
  emptied["detections"]["rejected"] = json::array();
  for (size_t k = 0; k < found; ++k) {
    refuse(seeing[0], coded->internal, "the resection refuses 9 of the image's 17 labels");
  }
  refuse(seeing[1], coded->internal, against_field);
  refuse(seeing[2], coded->internal, against_field);
  refuse(seeing[1], other->internal, "disagrees with 6 other coded markers");
  refuse(seeing[2], other->internal, "disagrees with 6 other coded markers");
  WriteJson(epoch_json, doc);

  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 0) << err_.str();
  EXPECT_NE(out_.str().find(fmt::format("warning: s1/e0001/cam{}: {} markers found, none labelled "
                                        "(the resection refuses 9 of the image's 17 labels); "
                                        "image not used",
                                        emptied_camera, found)),
            std::string::npos)
      << out_.str();
  EXPECT_NE(out_.str().find("warning: coded marker " + code +
                            " was refused in 2 of the 2 images that show it (first s1/e0001/cam"),
            std::string::npos)
      << out_.str();
  EXPECT_EQ(out_.str().find("coded marker " + FormatExternalCode(other->code)), std::string::npos)
      << out_.str();
}

// --export takes a list as rigcal capture and rigcald.conf do, and may be
// repeated; a wrong name in a list is one line, nothing written.
TEST_F(CalibrateBadInput, ExportTakesAListOrRepeats) {
  ASSERT_EQ(
      Run({"--epochs", (dir_ / "s1").string(), "--export", "opencv, kalibr", "--export", "opencv"}),
      0)
      << err_.str();
  EXPECT_TRUE(fs::is_regular_file(dir_ / "opencv.yaml"));
  EXPECT_TRUE(fs::is_regular_file(dir_ / "camchain.yaml"));
  fs::remove(dir_ / "result.json");
  EXPECT_EQ(Run({"--epochs", (dir_ / "s1").string(), "--export", "opencv,colmpa"}), 2);
  EXPECT_NE(err_.str().find("rigcal calibrate: --export 'colmpa' is not an export format"),
            std::string::npos)
      << err_.str();
  EXPECT_FALSE(fs::exists(dir_ / "result.json"));
}

// Issue 32, item 2: calibrate printed no verdict and exited 0 where its own
// report said FAIL. It prints the report's verdicts with what to do about a
// FAIL, and --strict makes a FAIL exit 1 (the result is written all the same).
TEST_F(CalibrateBadInput, TheVerdictIsPrintedAndStrictMakesAFailExitOne) {
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 0) << err_.str();
  EXPECT_NE(out_.str().find("\nVerdict (as rigcal report's: --max-sigma0-px 0.5"),
            std::string::npos)
      << out_.str();
  EXPECT_NE(out_.str().find("PASS camera 0: RMS xy "), std::string::npos) << out_.str();
  EXPECT_NE(out_.str().find("PASS rig: σ0 "), std::string::npos) << out_.str();
  EXPECT_EQ(err_.str().find("FAIL"), std::string::npos) << err_.str();

  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string(), "--min-coverage", "1"}), 0) << err_.str();
  EXPECT_NE(err_.str().find("rigcal calibrate: the verdict is FAIL (camera 0"), std::string::npos)
      << err_.str();
  EXPECT_NE(err_.str().find("--strict makes this exit 1"), std::string::npos) << err_.str();
  fs::remove(dir_ / "result.json");
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string(), "--min-coverage", "1", "--strict"}), 1);
  EXPECT_TRUE(fs::exists(dir_ / "result.json"));
  // Lines are wrapped at 100 columns: read as one text.
  std::string text = out_.str();
  for (size_t at; (at = text.find("\n       ")) != std::string::npos;) text.replace(at, 8, " ");
  EXPECT_NE(text.find("FAIL camera 0: "), std::string::npos) << text;
  EXPECT_NE(text.find("- take more epochs with markers in the "), std::string::npos) << text;
  EXPECT_NE(text.find(" of its image, where it has none"), std::string::npos) << text;
}

// Issue 16, item 4: the same session twice, a marker listed twice, a copied
// session: each counted once, with a warning.
TEST_F(CalibrateBadInput, RepeatedDataCountsOnce) {
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 0) << err_.str();
  const int observations = Result().adjustment.observations;

  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string(), "--epochs", (dir_ / "s1" / ".").string(),
                 "--epochs", (dir_ / "s1" / ".." / "s1/").string()}),
            0)
      << err_.str();
  EXPECT_EQ(Result().adjustment.observations, observations);
  EXPECT_NE(out_.str().find("warning: session " + (dir_ / "s1" / ".").string() + " is " +
                            (dir_ / "s1").string() + " again; read once"),
            std::string::npos)
      << out_.str();

  fs::copy(dir_ / "s1", dir_ / "s1copy", fs::copy_options::recursive);
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string(), "--epochs", (dir_ / "s1copy").string()}), 0)
      << err_.str();
  EXPECT_EQ(Result().adjustment.observations, observations);
  const auto epochs = std::distance(fs::directory_iterator(dir_ / "s1"), fs::directory_iterator());
  EXPECT_NE(out_.str().find("warning: session " + (dir_ / "s1copy").string() + ": each of its " +
                            std::to_string(epochs) +
                            " epochs repeats the detections of s1 (a copied "
                            "session folder?); left out"),
            std::string::npos)
      << out_.str();
  EXPECT_EQ(out_.str().find("s1copy/e0000"), std::string::npos) << out_.str();
  // Issue 29, 5: with the per-batch analysis (Run gives --no-batches) the
  // copy had made the whole calibration fail, "batch s1copy: camera 0 never
  // sees the field".
  {
    std::ostringstream out, err;
    EXPECT_EQ(cli::RunRigcal({"calibrate", "--field", (dir_ / "field.csv").string(), "--epochs",
                              (dir_ / "s1").string(), "--epochs", (dir_ / "s1copy").string(),
                              "--out", (dir_ / "result.json").string()},
                             {out, err}),
              0)
        << err.str();
    EXPECT_EQ(Result().adjustment.observations, observations);
  }

  const fs::path epoch_json = dir_ / "s1" / "e0002" / "epoch.json";
  json doc = ReadJson(epoch_json);
  const std::vector<size_t> seeing = ImagesSeeing(doc, 2);
  ASSERT_FALSE(seeing.empty()) << "no image of " << epoch_json << " sees two control points";
  const int camera = doc["cameras"][seeing.front()]["index"];
  json& markers = doc["cameras"][seeing.front()]["detections"]["markers"];
  std::vector<size_t> common;  // markers that are control points
  for (size_t i = 0; i < markers.size(); ++i) {
    if (markers[i]["kind"] == "common") common.push_back(i);
  }
  ASSERT_GE(common.size(), 2u);
  markers.push_back(markers[common[0]]);  // listed twice: kept once
  json moved = markers[common[1]];
  moved["col"] = moved["col"].get<double>() + 40.0;
  markers.push_back(moved);  // at two places: neither is believed
  WriteJson(epoch_json, doc);
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 0) << err_.str();
  EXPECT_EQ(Result().adjustment.observations, observations - 2);
  EXPECT_NE(out_.str().find(fmt::format("warning: s1/e0002/cam{}: 3 of", camera)),
            std::string::npos)
      << out_.str();
}

// Issue 16, item 8: equal sizes, different pitch: the message says pitch.
TEST_F(CalibrateBadInput, APitchThatDiffersIsNamedAsThePitch) {
  const fs::path epoch_json = dir_ / "s1" / "e0001" / "epoch.json";
  json doc = ReadJson(epoch_json);
  const double pitch = doc["cameras"][2]["pixel_size_mm"];
  doc["cameras"][2]["pixel_size_mm"] = 2 * pitch;
  WriteJson(epoch_json, doc);
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 1);
  EXPECT_NE(
      err_.str().find("s1/e0001/cam2: pixel size " + fmt::format("{}", 2 * pitch) +
                      " mm differs from " + fmt::format("{}", pitch) + " mm of s1/e0000/cam2"),
      std::string::npos)
      << err_.str();
}

// Issue 16, item 6: without epoch.json's pitch and --pixel-size-mm the
// problem is solved in pixels; every standard deviation used to be lost
// (the normal matrix looked rank deficient). The values are those of the
// true pitch, in pixel units.
TEST_F(CalibrateBadInput, WithoutAPitchTheStandardDeviationsAreKept) {
  for (const auto& entry : fs::directory_iterator(dir_ / "s1")) {
    json doc = ReadJson(entry.path() / "epoch.json");
    for (json& cam : doc["cameras"]) cam.erase("pixel_size_mm");
    WriteJson(entry.path() / "epoch.json", doc);
  }
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 0) << err_.str();
  EXPECT_NE(out_.str().find("pixel size unknown"), std::string::npos) << out_.str();
  const CalibrationResult result = Result();
  ASSERT_EQ(result.cameras.size(), 8u);
  EXPECT_EQ(result.adjustment.extra.value("covariance", false), true);
  for (const ResultCamera& c : result.cameras) {
    const SimCamera& truth = scene_.rig.cameras[static_cast<size_t>(c.index)];
    EXPECT_EQ(c.geometry.pixel_size_mm, 1.0);
    EXPECT_NEAR(c.interior[kF], truth.interior[kF] / truth.geometry.pixel_size_mm,
                0.005 * c.interior[kF]);
    for (int k : {kX0, kY0, kF, kK1, kK2, kP1, kP2, kB1, kB2}) {
      EXPECT_TRUE(std::isfinite(c.interior_sigma[static_cast<size_t>(k)]))
          << "camera " << c.index << " " << kInteriorParamNames[static_cast<size_t>(k)];
      EXPECT_GT(c.interior_sigma[static_cast<size_t>(k)], 0.0);
    }
  }
}

// Issue 16, item 5: one image per camera with method A gave exit 0, a focal
// length three times the true one and a "perfect" fit. Now the camera is
// named: refused, or warned about where it is only poorly determined.
TEST_F(CalibrateBadInput, OneImagePerCameraIsRefusedNamingTheCamera) {
  // Each camera keeps the first of its images that sees the field (six
  // control points: enough to start it); its other images go.
  std::vector<fs::path> epochs;
  for (const auto& entry : fs::directory_iterator(dir_ / "s1")) epochs.push_back(entry.path());
  std::sort(epochs.begin(), epochs.end());
  std::set<int> kept;
  for (const fs::path& epoch : epochs) {
    json doc = ReadJson(epoch / "epoch.json");
    const std::vector<size_t> seeing = ImagesSeeing(doc, 6);
    json cameras = json::array();
    for (size_t i = 0; i < doc["cameras"].size(); ++i) {
      const json& image = doc["cameras"][i];
      const bool sees = std::find(seeing.begin(), seeing.end(), i) != seeing.end();
      if (sees && kept.insert(image["index"].get<int>()).second) {
        cameras.push_back(image);
      } else {
        fs::remove(epoch / image["image"].get<std::string>());  // the session lists files
      }
    }
    if (cameras.empty()) {
      fs::remove_all(epoch);
      continue;
    }
    doc["cameras"] = cameras;
    WriteJson(epoch / "epoch.json", doc);
  }
  ASSERT_EQ(kept.size(), 8u) << "a camera never sees the field";
  const int code = Run({"--epochs", (dir_ / "s1").string(), "--method", "single"});
  EXPECT_EQ(code, 1) << out_.str();
  EXPECT_NE(err_.str().find("rigcal calibrate: camera "), std::string::npos) << err_.str();
  EXPECT_NE(err_.str().find("not determined by its images"), std::string::npos) << err_.str();
  EXPECT_FALSE(fs::exists(dir_ / "result.json"));
}

// Issue 16, item 1: one gross error inside the image is rejected by the
// robust weighting; without it (--no-robust) it wrecks its camera, and the
// result is refused, not reported as success.
TEST_F(CalibrateBadInput, AWreckedCameraIsRefusedNotReportedAsSuccess) {
  const fs::path epoch_json = dir_ / "s1" / "e0002" / "epoch.json";
  json doc = ReadJson(epoch_json);
  // The first image of the epoch that sees a control point (not every
  // camera sees the field from every station).
  int camera = -1;
  for (json& cam : doc["cameras"]) {
    const double width = cam["width"];
    for (json& marker : cam["detections"]["markers"]) {
      if (marker["kind"] != "common") continue;
      // 600 px from where it is, still inside the image.
      const double col = marker["col"];
      marker["col"] = col > width / 2 ? col - 600.0 : col + 600.0;
      camera = cam["index"];
      break;
    }
    if (camera >= 0) break;
  }
  ASSERT_GE(camera, 0) << "no image of " << epoch_json << " sees a control point";
  WriteJson(epoch_json, doc);
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 0) << err_.str();
  EXPECT_LT(Result().cameras[static_cast<size_t>(camera)].rms_xy_px, 0.3);
  fs::remove(dir_ / "result.json");
  EXPECT_EQ(Run({"--epochs", (dir_ / "s1").string(), "--no-robust"}), 1) << out_.str();
  EXPECT_NE(err_.str().find(fmt::format("rigcal calibrate: camera {}: its ", camera)),
            std::string::npos)
      << err_.str();
  EXPECT_NE(err_.str().find("no consistent solution"), std::string::npos) << err_.str();
  EXPECT_FALSE(fs::exists(dir_ / "result.json"));
}

// Issue 16, item 8: --out into a missing or read-only folder failed only
// after the whole solve, naming the temporary; a stale temporary a kill left
// stayed for good.
TEST_F(CalibrateBadInput, OutIsCheckedFirstAndStaleTemporariesGo) {
  const fs::path missing = dir_ / "no" / "such" / "result.json";
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}, missing), 1);
  EXPECT_EQ(err_.str(), "rigcal calibrate: --out " + missing.string() + ": folder " +
                            missing.parent_path().string() + " does not exist\n");
  EXPECT_EQ(out_.str(), "");  // nothing was solved
  std::ofstream(dir_ / "file") << "x";
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}, dir_ / "file" / "result.json"), 1);
  EXPECT_NE(err_.str().find("is not a folder"), std::string::npos) << err_.str();
  EXPECT_EQ(err_.str().find(".tmp."), std::string::npos) << err_.str();
  // An empty --out, or one that names a folder, is said before the work
  // (it was ": rename failed: Device or resource busy" after it).
  {
    std::ostringstream out, err;
    ASSERT_EQ(cli::RunRigcal({"calibrate", "--field", (dir_ / "field.csv").string(), "--epochs",
                              (dir_ / "s1").string(), "--out", ""},
                             {out, err}),
              1);
    EXPECT_EQ(err.str(),
              "rigcal calibrate: --out an empty path where a file to write was expected\n");
    EXPECT_EQ(out.str(), "");
  }
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}, dir_ / "sub/"), 1);
  EXPECT_NE(err_.str().find("names a folder, not a file to write"), std::string::npos)
      << err_.str();
  if (::geteuid() != 0) {  // root writes into read-only folders
    fs::create_directories(dir_ / "ro");
    fs::permissions(dir_ / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}, dir_ / "ro" / "result.json"), 1);
    EXPECT_NE(err_.str().find("cannot write into folder"), std::string::npos) << err_.str();
    fs::permissions(dir_ / "ro", fs::perms::owner_all);
  }

  // What a kill during the write left beside the result is removed.
  std::ofstream(dir_ / ".result.json.tmp.5eed") << "half a result";
  std::ofstream(dir_ / ".other.json.tmp.5eed") << "someone else's";
  ASSERT_EQ(Run({"--epochs", (dir_ / "s1").string()}), 0) << err_.str();
  EXPECT_FALSE(fs::exists(dir_ / ".result.json.tmp.5eed"));
  EXPECT_TRUE(fs::exists(dir_ / ".other.json.tmp.5eed"));
}

// Issue 29, items 1 and 2: --out never replaces what is not the command's
// to replace. Each is refused in one line before anything is read, and the
// file at the path is as it was.
TEST_F(CalibrateBadInput, OutNeverReplacesAnInputOrAFileOfAnotherKind) {
  const std::string epochs = (dir_ / "s1").string();
  const auto field_text = ReadFile(dir_ / "field.csv");
  ASSERT_TRUE(field_text.ok());
  // The field file of the same run.
  ASSERT_EQ(Run({"--epochs", epochs}, dir_ / "field.csv"), 2);
  EXPECT_EQ(err_.str(), "rigcal calibrate: --out " + (dir_ / "field.csv").string() +
                            " is the --field file; give another path\n");
  EXPECT_EQ(*ReadFile(dir_ / "field.csv"), *field_text);
  // A file of another kind: an image, someone's notes.
  std::ofstream(dir_ / "notes.txt") << "my notes";
  ASSERT_EQ(Run({"--epochs", epochs}, dir_ / "notes.txt"), 2);
  EXPECT_NE(err_.str().find("notes.txt: exists and is not a rigcal result"), std::string::npos)
      << err_.str();
  EXPECT_EQ(*ReadFile(dir_ / "notes.txt"), "my notes");
  EXPECT_EQ(out_.str(), "");  // nothing was solved
  // A FIFO: refused at once, without blocking on it.
  ASSERT_EQ(::mkfifo((dir_ / "pipe").c_str(), 0600), 0);
  ASSERT_EQ(Run({"--epochs", epochs}, dir_ / "pipe"), 1);
  EXPECT_NE(err_.str().find("is a FIFO, not a regular file"), std::string::npos) << err_.str();
  EXPECT_TRUE(fs::is_fifo(dir_ / "pipe"));
  // The report over the result, the same run.
  ASSERT_EQ(Run({"--epochs", epochs, "--report", (dir_ / "result.json").string()}), 2);
  EXPECT_NE(err_.str().find("--report " + (dir_ / "result.json").string() + " is the --out file"),
            std::string::npos)
      << err_.str();

  // A result of its own is replaced, as every re-run does; then report and
  // export refuse to write over it.
  ASSERT_EQ(Run({"--epochs", epochs}), 0) << err_.str();
  ASSERT_EQ(Run({"--epochs", epochs}), 0) << err_.str();
  const auto result_text = ReadFile(dir_ / "result.json");
  ASSERT_TRUE(result_text.ok());
  std::ostringstream out, err;
  const fs::path result = dir_ / "result.json";
  EXPECT_EQ(cli::RunRigcal({"report", result.string(), "--out", result.string()}, {out, err}), 2);
  EXPECT_NE(err.str().find("is the RESULT file"), std::string::npos) << err.str();
  EXPECT_EQ(cli::RunRigcal({"report", result.string(), "--out", (dir_ / "notes.txt").string()},
                           {out, err}),
            1);
  EXPECT_NE(err.str().find("notes.txt: exists and is not a rigcal report"), std::string::npos)
      << err.str();
  EXPECT_EQ(
      cli::RunRigcal({"export", "--format", "opencv", result.string(), "--out", result.string()},
                     {out, err}),
      2);
  EXPECT_NE(err.str().find("--out " + result.string() + " is the result file"), std::string::npos)
      << err.str();
  EXPECT_EQ(*ReadFile(result), *result_text);
  EXPECT_EQ(*ReadFile(dir_ / "notes.txt"), "my notes");
}

}  // namespace
}  // namespace rigcal
