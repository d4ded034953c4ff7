// SPDX-License-Identifier: Apache-2.0
#include "tools/rigcal/live_view.h"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <sstream>
#include <thread>

#include "util/log.h"

namespace rigcal::cli {
namespace {

using json = nlohmann::json;

json Status(int cameras) {
  json s = {{"verdict", "ok"},
            {"epochs", 3},
            {"thresholds", {{"points", 6}}},
            {"calibration", {{"state", "idle"}}}};
  json cams = json::array();
  for (int i = 0; i < cameras; ++i) {
    cams.push_back({{"index", i},
                    {"state", "streaming"},
                    {"verdict", i == 0 ? "aim" : "enough"},
                    {"labelled", 10 + i},
                    {"coded", 4},
                    {"too_small", 2},
                    {"coverage", 0.33},
                    {"clipped_over", 0.01},
                    {"clipped_under", 0.0},
                    {"usable_epochs", 3},
                    {"fps", 30.0},
                    {"drops", 0}});
  }
  s["cameras"] = cams;
  return s;
}

// What a terminal shows after `text`: enough of VT100 for the view's codes
// (CR, LF, CSI n A, CSI J); anything else that starts with ESC fails.
class Screen {
 public:
  explicit Screen(size_t width) : width_(width) {}
  void Feed(const std::string& text) {
    for (size_t i = 0; i < text.size(); ++i) {
      const char c = text[i];
      if (c == '\r') {
        col_ = 0;
      } else if (c == '\n') {
        col_ = 0;  // the tty's ONLCR
        ++row_;
      } else if (c == '\x1b') {
        ASSERT_LT(i + 1, text.size());
        ASSERT_EQ(text[i + 1], '[') << "unexpected escape";
        size_t j = i + 2;
        int n = 0;
        while (j < text.size() && std::isdigit(static_cast<unsigned char>(text[j]))) {
          n = n * 10 + (text[j++] - '0');
        }
        ASSERT_LT(j, text.size());
        if (text[j] == 'A') {
          row_ -= std::min(row_, static_cast<size_t>(n));
        } else if (text[j] == 'J') {
          Line().resize(col_);
          rows_.resize(row_ + 1);
        } else {
          FAIL() << "unexpected CSI " << text[j];
        }
        i = j;
      } else {
        ASSERT_LT(col_, width_) << "a line wrapped";
        std::string& line = Line();
        if (line.size() <= col_) line.resize(col_ + 1, ' ');
        line[col_++] = c;
      }
    }
  }
  std::vector<std::string> rows() const {
    std::vector<std::string> out = rows_;
    while (!out.empty() && out.back().empty()) out.pop_back();
    return out;
  }

 private:
  std::string& Line() {
    if (rows_.size() <= row_) rows_.resize(row_ + 1);
    return rows_[row_];
  }
  size_t width_;
  size_t row_ = 0, col_ = 0;
  std::vector<std::string> rows_;
};

TEST(LiveBlockLinesTest, FitsEveryWidthAndShrinksWhenNarrow) {
  const json s = Status(8);
  for (const int width : {30, 40, 60, 80, 100, 120, 200}) {
    const auto lines = LiveBlockLines(s, 40, width);
    ASSERT_EQ(lines.size(), 9u);
    for (const std::string& line : lines) {
      EXPECT_LT(line.size(), static_cast<size_t>(width)) << width << ": " << line;
      EXPECT_EQ(line.find('\x1b'), std::string::npos);
    }
  }
  const std::string wide = LiveBlockLines(s, 40, 200)[1];
  EXPECT_NE(wide.find("labelled  10/6"), std::string::npos) << wide;
  EXPECT_NE(wide.find("too small   2"), std::string::npos) << wide;
  EXPECT_NE(wide.find("coverage  33%"), std::string::npos) << wide;
  EXPECT_NE(wide.find("aim"), std::string::npos) << wide;
  // At 80 columns the short forms keep every count.
  const std::string medium = LiveBlockLines(s, 40, 80)[1];
  EXPECT_NE(medium.find("pts 10/6"), std::string::npos) << medium;
  EXPECT_NE(medium.find("cov 33%"), std::string::npos) << medium;
  EXPECT_NE(medium.find("small 2"), std::string::npos) << medium;
  // Narrow: the camera, its verdict and its points stay; the rest goes first.
  const std::string narrow = LiveBlockLines(s, 40, 30)[1];
  EXPECT_NE(narrow.find("c0"), std::string::npos) << narrow;
  EXPECT_NE(narrow.find("aim"), std::string::npos) << narrow;
  EXPECT_NE(narrow.find("pts 10/6"), std::string::npos) << narrow;
  EXPECT_NE(LiveBlockLines(s, 40, 120)[0].find("3/40 epochs"), std::string::npos);
}

TEST(LiveTerminalTest, LogLinesScrollAboveTheBlockAndNothingGarbles) {
  for (const int width : {80, 120}) {
    std::ostringstream out;
    LiveTerminal view(out, /*tty=*/true, [width] { return width; });
    json s = Status(8);
    for (int i = 0; i < 20; ++i) {
      s["epochs"] = i;
      view.Draw(s, 40);
      view.Log(fmt::format("log line {} with some text", i));
      // A shorter block after a longer one: the old lines must go.
      if (i == 10) s["cameras"].erase(7);
    }
    view.Draw(s, 40);
    Screen screen(static_cast<size_t>(width));
    screen.Feed(out.str());
    const auto rows = screen.rows();
    const auto block = LiveBlockLines(s, 40, width);
    ASSERT_EQ(rows.size(), 20 + block.size()) << out.str();
    for (int i = 0; i < 20; ++i) {
      EXPECT_EQ(rows[static_cast<size_t>(i)], fmt::format("log line {} with some text", i));
    }
    for (size_t i = 0; i < block.size(); ++i) EXPECT_EQ(rows[20 + i], block[i]);
  }
}

TEST(LiveTerminalTest, LogsFromOtherThreadsStayWhole) {
  std::ostringstream out;
  LiveTerminal view(out, /*tty=*/true, [] { return 100; });
  const json s = Status(4);
  std::thread logger([&] {
    for (int i = 0; i < 200; ++i) view.Log(fmt::format("worker line {}", i));
  });
  for (int i = 0; i < 200; ++i) view.Draw(s, 10);
  logger.join();
  view.Draw(s, 10);
  Screen screen(100);
  screen.Feed(out.str());
  const auto rows = screen.rows();
  ASSERT_EQ(rows.size(), 200u + 5u);
  for (int i = 0; i < 200; ++i)
    EXPECT_EQ(rows[static_cast<size_t>(i)], fmt::format("worker line {}", i));
}

TEST(LiveTerminalTest, PlainModeHasNoEscapeCodes) {
  std::ostringstream out;
  LiveTerminal view(out, /*tty=*/false, [] { return 40; });
  view.Draw(Status(2), 5);
  view.Log("a log line");
  view.Draw(Status(2), 5);
  const std::string text = out.str();
  EXPECT_EQ(text.find('\x1b'), std::string::npos);
  EXPECT_NE(text.find("a log line\n"), std::string::npos);
  // Plain lines are whole, not cut to a terminal width.
  EXPECT_NE(text.find("labelled  10/6"), std::string::npos) << text;
}

TEST(LiveTerminalTest, RoutedLogsGoThroughTheView) {
  std::ostringstream out;
  LiveTerminal view(out, /*tty=*/true, [] { return 120; });
  {
    RouteLogsTo route(&view);
    view.Draw(Status(1), 3);
    Log()->warn("something to say");
    PrefixedLog("cam9")->warn("a camera speaks");
  }
  Screen screen(120);
  screen.Feed(out.str());
  const auto rows = screen.rows();
  ASSERT_EQ(rows.size(), 4u) << out.str();
  EXPECT_NE(rows[0].find("something to say"), std::string::npos);
  EXPECT_NE(rows[1].find("[cam9] a camera speaks"), std::string::npos);
  EXPECT_NE(rows[2].find("rig ok"), std::string::npos);
}

}  // namespace
}  // namespace rigcal::cli
