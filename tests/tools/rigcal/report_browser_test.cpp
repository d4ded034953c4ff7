// SPDX-License-Identifier: Apache-2.0
// Issue 14: the calibration report in a real browser. `rigcal calibrate
// --report` on the default simulated ring (8 cameras, two batches, check
// points) and on a rendered chessboard; each page is loaded in Debian's
// headless chromium with a checker script added to a copy of it: no script
// error, every figure with a box of non-zero size, no resource fetched; the
// page itself holds no network reference; a screenshot is not blank; it
// prints to a PDF of several pages.
//
// RIGCAL_REPORT_SCREENSHOT=PATH also writes the ring's screenshot there,
// scaled down for the README (docs/report.png is made this way).

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <sstream>

#include "calib/board/board.h"
#include "calib/model/rotation.h"
#include "tests/calib/adjust/fixture.h"
#include "tests/calib/adjust/sim_data.h"
#include "tests/calib/adjust/sim_session.h"
#include "tests/calib/board/render_board.h"
#include "tools/rigcal/command.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

fs::path TestDir(const std::string& name) {
  const fs::path dir = fs::path(RIGCAL_BINARY_DIR) / "test_tmp" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

bool HaveChromium() { return std::system("command -v chromium >/dev/null 2>&1") == 0; }

// The flags of BRIEF.md: no network of its own, a fresh profile each run.
std::string Chromium(const fs::path& profile) {
  return "timeout 180 chromium --headless --no-sandbox --disable-gpu --disable-quic "
         "--no-first-run --disable-background-networking --disable-component-update "
         "--disable-sync --disable-dev-shm-usage --user-data-dir=" +
         profile.string();
}

// Runs on load: figure boxes, resources fetched, errors; written into the
// DOM that --dump-dom prints.
constexpr const char* kChecker = R"(<script>
window.__rigcalErrors = [];
window.addEventListener('error', function (e) {
  window.__rigcalErrors.push(String(e.message || (e.target && (e.target.src || e.target.href)) || e));
}, true);
window.addEventListener('load', function () {
  var figures = Array.prototype.slice.call(document.querySelectorAll('figure'));
  var empty = figures.filter(function (f) {
    var r = f.getBoundingClientRect(), s = f.querySelector('svg');
    var q = s ? s.getBoundingClientRect() : {width: 0, height: 0};
    return !(r.width > 0 && r.height > 0 && q.width > 0 && q.height > 0);
  }).map(function (f) { return f.id; });
  // Text boxes: none overlaps another of its figure, none leaves its canvas.
  var overlaps = [], clipped = [];
  Array.prototype.forEach.call(document.querySelectorAll('svg'), function (svg) {
    var view = svg.viewBox && svg.viewBox.baseVal;
    var owner = (svg.closest('figure') || {}).id || '?';
    // Each text's box in the canvas's units, its own rotation applied.
    var toCanvas = svg.getScreenCTM().inverse();
    var boxes = Array.prototype.map.call(svg.querySelectorAll('text'), function (t) {
      var b = t.getBBox(), m = toCanvas.multiply(t.getScreenCTM());
      var xs = [], ys = [];
      [[b.x, b.y], [b.x + b.width, b.y], [b.x, b.y + b.height],
       [b.x + b.width, b.y + b.height]].forEach(function (c) {
        var p = svg.createSVGPoint();
        p.x = c[0]; p.y = c[1];
        p = p.matrixTransform(m);
        xs.push(p.x); ys.push(p.y);
      });
      var x0 = Math.min.apply(null, xs), y0 = Math.min.apply(null, ys);
      return {x: x0, y: y0, w: Math.max.apply(null, xs) - x0, h: Math.max.apply(null, ys) - y0,
              text: t.textContent};
    }).filter(function (b) { return b.w > 0 && b.h > 0; });
    boxes.forEach(function (a, i) {
      if (view && view.width > 0 &&
          (a.x < view.x - 1 || a.y < view.y - 1 || a.x + a.w > view.x + view.width + 1 ||
           a.y + a.h > view.y + view.height + 1)) {
        clipped.push(owner + ': ' + a.text);
      }
      for (var j = i + 1; j < boxes.length; ++j) {
        var b = boxes[j];
        var dx = Math.min(a.x + a.w, b.x + b.w) - Math.max(a.x, b.x);
        var dy = Math.min(a.y + a.h, b.y + b.h) - Math.max(a.y, b.y);
        if (dx > 1 && dy > 1) overlaps.push(owner + ': "' + a.text + '" / "' + b.text + '"');
      }
    });
  });
  var out = document.createElement('pre');
  out.id = 'rigcal-check';
  out.textContent = JSON.stringify({
    overlaps: overlaps, clipped: clipped,
    figures: figures.length, svgs: document.querySelectorAll('svg').length, empty: empty,
    resources: performance.getEntriesByType('resource').map(function (e) { return e.name; }),
    errors: window.__rigcalErrors});
  document.body.appendChild(out);
});
</script>)";

std::string Unescape(std::string s) {
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&amp;", "&"}}) {
    for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()))
      s.replace(p, from.size(), to);
  }
  return s;
}

// What a browser sees of the page: the checker's findings.
void CheckInBrowser(const fs::path& html_path, const fs::path& dir, const std::string& name,
                    int min_figures) {
  const auto html = ReadFile(html_path);
  ASSERT_TRUE(html.ok()) << html.error();
  EXPECT_LT(html->size(), 5'000'000u);
  // No reference to anything outside the page, in any form a browser loads.
  const std::regex outside(
      R"((https?:|ftp:|file:|//[a-z0-9]|\bsrc\s*=|\bhref\s*=\s*"[^#]|url\(|@import|<link|<img|<iframe|<object|<embed))",
      std::regex::icase);
  std::smatch m;
  EXPECT_FALSE(std::regex_search(*html, m, outside)) << name << ": " << m.str();
  EXPECT_EQ(html->find("<script"), std::string::npos) << name;

  std::string checked = *html;
  const size_t head = checked.find("<head>");
  ASSERT_NE(head, std::string::npos);
  checked.insert(head + 6, kChecker);
  const fs::path checked_path = dir / (name + ".checked.html");
  std::ofstream(checked_path) << checked;
  const fs::path dom = dir / (name + ".dom.html"), log = dir / (name + ".chromium.log");
  const std::string dump = Chromium(dir / (name + ".profile-dom")) +
                           " --virtual-time-budget=10000 --enable-logging=stderr --v=0 "
                           "--dump-dom 'file://" +
                           fs::absolute(checked_path).string() + "' >'" + dom.string() + "' 2>'" +
                           log.string() + "'";
  ASSERT_EQ(std::system(dump.c_str()), 0) << dump;
  const auto dumped = ReadFile(dom);
  ASSERT_TRUE(dumped.ok()) << dumped.error();
  const std::regex check_re(R"re(<pre id="rigcal-check">([^<]*)</pre>)re");
  std::smatch found;
  ASSERT_TRUE(std::regex_search(*dumped, found, check_re))
      << name << ": the checker did not run; chromium log in " << log;
  const auto check = nlohmann::json::parse(Unescape(found[1].str()));
  std::printf("%s: %zu bytes, %d figures, %d svg, fetched %zu, errors %zu\n", name.c_str(),
              html->size(), check["figures"].get<int>(), check["svgs"].get<int>(),
              check["resources"].size(), check["errors"].size());
  EXPECT_GE(check["figures"].get<int>(), min_figures) << name;
  EXPECT_TRUE(check["empty"].empty()) << name << ": figures without a box: " << check["empty"];
  // Issue 32: contour labels overlapped ("15 px10 px 5 px"), a colour bar's
  // label was cut at the canvas edge.
  EXPECT_TRUE(check["overlaps"].empty()) << name << ": text over text: " << check["overlaps"];
  EXPECT_TRUE(check["clipped"].empty()) << name << ": text off its canvas: " << check["clipped"];
  EXPECT_TRUE(check["resources"].empty()) << name << ": fetched " << check["resources"];
  EXPECT_TRUE(check["errors"].empty()) << name << ": " << check["errors"];
  const auto log_text = ReadFile(log);
  if (log_text.ok()) {
    EXPECT_EQ(log_text->find("Uncaught"), std::string::npos) << name << ": " << *log_text;
  }

  // A screenshot of the page as it is (no checker), not blank.
  const fs::path png = dir / (name + ".png");
  const std::string shot = Chromium(dir / (name + ".profile-shot")) +
                           " --hide-scrollbars --window-size=1280,1400 --screenshot='" +
                           png.string() + "' 'file://" + fs::absolute(html_path).string() +
                           "' >/dev/null 2>&1";
  ASSERT_EQ(std::system(shot.c_str()), 0) << shot;
  const cv::Mat image = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << png;
  EXPECT_EQ(image.cols, 1280);
  cv::Mat gray, ink;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  cv::threshold(gray, ink, 200, 255, cv::THRESH_BINARY_INV);
  const double inked = cv::countNonZero(ink) / static_cast<double>(ink.total());
  cv::Mat hsv;
  cv::cvtColor(image, hsv, cv::COLOR_BGR2HSV);
  std::vector<cv::Mat> channels;
  cv::split(hsv, channels);
  cv::Mat coloured;
  cv::threshold(channels[1], coloured, 80, 255, cv::THRESH_BINARY);
  const double colour = cv::countNonZero(coloured) / static_cast<double>(coloured.total());
  std::printf("%s screenshot: %.1f %% ink, %.1f %% coloured\n", name.c_str(), 100 * inked,
              100 * colour);
  EXPECT_GT(inked, 0.03) << name << ": the screenshot is (nearly) blank";
  EXPECT_GT(colour, 0.01) << name << ": no figure colour in the screenshot";

  // It prints: a PDF of several pages.
  const fs::path pdf = dir / (name + ".pdf");
  const std::string print = Chromium(dir / (name + ".profile-pdf")) +
                            " --no-pdf-header-footer "
                            "--print-to-pdf='" +
                            pdf.string() + "' 'file://" + fs::absolute(html_path).string() +
                            "' >/dev/null 2>&1";
  ASSERT_EQ(std::system(print.c_str()), 0) << print;
  const auto pdf_bytes = ReadFile(pdf);
  ASSERT_TRUE(pdf_bytes.ok()) << pdf_bytes.error();
  EXPECT_EQ(pdf_bytes->rfind("%PDF-", 0), 0u) << name;
  size_t pages = 0;
  for (size_t p = pdf_bytes->find("/Type /Page"); p != std::string::npos;
       p = pdf_bytes->find("/Type /Page", p + 1)) {
    pages += pdf_bytes->compare(p, 12, "/Type /Pages") != 0;
  }
  std::printf("%s: printed %zu pages, %zu bytes\n", name.c_str(), pages, pdf_bytes->size());
  EXPECT_GT(pages, 2u) << name;

  if (const char* out = std::getenv("RIGCAL_REPORT_SCREENSHOT"); out && name == "ring") {
    cv::Mat small;
    cv::resize(image, small, cv::Size(), 0.625, 0.625, cv::INTER_AREA);
    // A palette of 64 levels per channel keeps the PNG small.
    small = (small / 8) * 8;
    ASSERT_TRUE(cv::imwrite(out, small, {cv::IMWRITE_PNG_COMPRESSION, 9}));
    std::printf("screenshot written to %s\n", out);
  }
}

int Rigcal(std::vector<std::string> args, std::string* out_text) {
  std::ostringstream out, err;
  const int code = cli::RunRigcal(args, {out, err});
  *out_text = out.str() + err.str();
  return code;
}

TEST(ReportBrowser, DefaultSimulatedRing) {
  if (!HaveChromium()) GTEST_SKIP() << "chromium is not installed (scripts/install-deps.sh)";
  const fs::path dir = TestDir("ReportBrowserRing");
  SceneOptions options;  // the default ring: 8 cameras, 2 batches of 3-6 stations
  options.seed = 14;
  options.field.survey_sigma_mm = 0.0;
  auto scene = MakeSyntheticScene(options);
  ASSERT_TRUE(scene.ok()) << scene.error();
  const Observations observations = NoisyObservations(*scene, 0.1, 5);
  ASSERT_TRUE(WriteFieldFile(dir / "field.csv", scene->field.surveyed).ok());
  std::vector<std::string> args = {"calibrate", "--field", (dir / "field.csv").string()};
  for (size_t b = 0; b < scene->batches.size(); ++b) {
    testing::WriteSimSession(*scene, observations, b, dir / scene->batches[b].name);
    args.insert(args.end(), {"--epochs", (dir / scene->batches[b].name).string()});
  }
  if (testing::kSanitizedBuild) args.push_back("--no-batches");
  args.insert(args.end(), {"--check-points", "12", "--out", (dir / "result.json").string(),
                           "--report", (dir / "report.html").string()});
  std::string out;
  ASSERT_EQ(Rigcal(args, &out), 0) << out;
  EXPECT_NE(out.find("report written to " + (dir / "report.html").string()), std::string::npos)
      << out;
  EXPECT_TRUE(fs::exists(dir / "result.residuals.json"));
  // 8 cameras x 6 figures, 4 views, check points (and batch stability).
  CheckInBrowser(dir / "report.html", dir, "ring", 8 * 6 + 5);

  // rigcal report on its own writes the same page from the files.
  ASSERT_EQ(Rigcal({"report", (dir / "result.json").string(), "--out",
                    (dir / "again.html").string(), "--max-rms-px", "0.01"},
                   &out),
            0)
      << out;
  const auto again = ReadFile(dir / "again.html");
  ASSERT_TRUE(again.ok());
  EXPECT_NE(again->find("FAIL"), std::string::npos);  // 0.1 px noise against 0.01 px
  EXPECT_NE(again->find("--max-rms-px 0.01"), std::string::npos);
  EXPECT_EQ(
      Rigcal({"report", (dir / "missing.json").string(), "--out", (dir / "x.html").string()}, &out),
      1);
  EXPECT_NE(out.find("missing.json"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "x.html"));
}

TEST(ReportBrowser, ChessboardCalibration) {
  if (!HaveChromium()) GTEST_SKIP() << "chromium is not installed (scripts/install-deps.sh)";
  const fs::path dir = TestDir("ReportBrowserBoard");
  const testing::BoardRig rig = testing::TwoCameraBoardRig();
  const ImageGeometry& g = rig.geometry;
  const fs::path session = dir / "board";
  int id = 0;
  for (const Eigen::Vector3d& eye : rig.eyes) {
    const Rigid3d board_from_master = testing::LookAt(eye, rig.target);
    char name[16];
    std::snprintf(name, sizeof name, "e%04d", id++);
    fs::create_directories(session / name);
    nlohmann::json cams = nlohmann::json::array();
    for (int cam = 0; cam < 2; ++cam) {
      const Rigid3d board_from_cam =
          cam == 0 ? board_from_master : board_from_master * rig.master_from_cam;
      const std::string image = "cam" + std::to_string(cam) + ".png";
      ASSERT_TRUE(
          cv::imwrite((session / name / image).string(),
                      testing::RenderBoard(rig.board, rig.interiors[static_cast<size_t>(cam)], g,
                                           board_from_cam, 2)));
      cams.push_back({{"index", cam},
                      {"image", image},
                      {"width", g.width},
                      {"height", g.height},
                      {"pixel_size_mm", g.pixel_size_mm}});
    }
    std::ofstream(session / name / "epoch.json")
        << nlohmann::json{{"format", "rigcal.epoch/1"}, {"id", name}, {"cameras", cams}}.dump(1);
  }
  std::string out;
  ASSERT_EQ(
      Rigcal({"calibrate", "--target", "chessboard:9x6:30", "--epochs", session.string(), "--out",
              (dir / "result.json").string(), "--report", (dir / "report.html").string()},
             &out),
      0)
      << out;
  EXPECT_NE(out.find("report written to"), std::string::npos) << out;
  CheckInBrowser(dir / "report.html", dir, "board", 2 * 6 + 4);
  const auto html = ReadFile(dir / "report.html");
  ASSERT_TRUE(html.ok());
  EXPECT_NE(html->find("planar board"), std::string::npos);
}

}  // namespace
}  // namespace rigcal
