// SPDX-License-Identifier: Apache-2.0
// The report's SVG writer: escaping, numbers, ticks, the colour scale,
// scales of a plot and arrows.

#include "calib/report/svg.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rigcal {
namespace {

TEST(Svg, EscapesTextAndAttributes) {
  EXPECT_EQ(XmlEscape("a<b & \"c\" 'd'>"), "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
  Canvas canvas(100, 50, "label \"<x>\"");
  canvas.Text(1, 2, "</svg><script>alert(1)</script>");
  canvas.Rect(0, 0, 1, 1, "#fff", "none", "tip & <b>");
  const std::string out = canvas.Finish();
  EXPECT_EQ(out.find("<script>"), std::string::npos);
  EXPECT_NE(out.find("&lt;/svg&gt;&lt;script&gt;"), std::string::npos);
  EXPECT_NE(out.find("aria-label=\"label &quot;&lt;x&gt;&quot;\""), std::string::npos);
  EXPECT_NE(out.find("<title>tip &amp; &lt;b&gt;</title>"), std::string::npos);
  EXPECT_EQ(out.rfind("</svg>"), out.size() - 6);
  EXPECT_EQ(out.find("http"), std::string::npos);  // no xmlns or any other URL
}

TEST(Svg, NumbersAreShortAndFinite) {
  EXPECT_EQ(SvgNumber(1.26, 1), "1.3");
  EXPECT_EQ(SvgNumber(2.0, 3), "2");
  EXPECT_EQ(SvgNumber(-0.01, 1), "0");
  EXPECT_EQ(SvgNumber(-12.5, 2), "-12.5");
  EXPECT_EQ(SvgNumber(std::nan(""), 2), "-");
}

TEST(Svg, NiceTicksAreRoundAndInside) {
  EXPECT_EQ(NiceTicks(0, 10, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  const auto t = NiceTicks(-0.37, 0.81, 5);
  ASSERT_FALSE(t.empty());
  EXPECT_GE(t.front(), -0.37);
  EXPECT_LE(t.back(), 0.81);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 0.5);
  EXPECT_TRUE(NiceTicks(1, 1).empty());
  EXPECT_TRUE(NiceTicks(0, std::nan("")).empty());
}

TEST(Svg, ViridisEndsAndClamps) {
  EXPECT_EQ(Viridis(0.0).Hex(), "#440154");
  EXPECT_EQ(Viridis(1.0).Hex(), "#fde725");
  EXPECT_EQ(Viridis(-3.0), Viridis(0.0));
  EXPECT_EQ(Viridis(7.0), Viridis(1.0));
  EXPECT_EQ(Viridis(0.5).Hex(), "#21918c");
  EXPECT_EQ(Viridis(std::nan("")).Hex(), "#a0a0a0");
}

TEST(Svg, PlotMapsDataOntoItsBox) {
  Canvas canvas(200, 100, "plot");
  const Plot up(&canvas, {10, 20, 100, 50}, 0, 10, 0, 5);
  EXPECT_DOUBLE_EQ(up.X(0), 10);
  EXPECT_DOUBLE_EQ(up.X(10), 110);
  EXPECT_DOUBLE_EQ(up.Y(0), 70);  // y up: the bottom edge
  EXPECT_DOUBLE_EQ(up.Y(5), 20);
  const Plot down(&canvas, {10, 20, 100, 50}, 0, 10, 0, 5, /*y_down=*/true);
  EXPECT_DOUBLE_EQ(down.Y(0), 20);
  EXPECT_DOUBLE_EQ(down.XScale(), 10);
  double x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;
  EqualAspect({0, 0, 200, 100}, &x_lo, &x_hi, &y_lo, &y_hi);
  EXPECT_DOUBLE_EQ((x_hi - x_lo) / (y_hi - y_lo), 2.0);
  EXPECT_DOUBLE_EQ(x_lo + x_hi, 1.0);  // centred
}

TEST(Svg, ArrowsHaveHeadsOnlyWhenLongEnough) {
  ArrowPath a(4.0);
  a.Add(10, 10, 3, 0);  // shorter than two heads: a plain line
  EXPECT_EQ(a.d(), "M10 10l3 0");
  ArrowPath b(4.0);
  b.Add(0, 0, 20, 0);
  // Tip at (20, 0), barbs back to about (16.4, ±1.7).
  EXPECT_EQ(b.d(), "M0 0l20 0l-3.6 -1.7m3.6 1.7l-3.6 1.7");
  ArrowPath c;
  c.Add(0, 0, std::nan(""), 1);
  EXPECT_TRUE(c.empty());
}

TEST(Svg, ColourBarLabelsItsRange) {
  Canvas canvas(100, 200, "bar");
  ColourBar(&canvas, {10, 20, 10, 150}, 0, 0.4, "σ px");
  const std::string out = canvas.Finish();
  EXPECT_NE(out.find(">σ px<"), std::string::npos);
  EXPECT_NE(out.find(">0.4<"), std::string::npos);
  EXPECT_NE(out.find(Viridis(0.5 / 24).Hex()), std::string::npos);
}

}  // namespace
}  // namespace rigcal
