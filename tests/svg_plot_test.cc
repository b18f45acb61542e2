// The SVG plotter: tick choice and a well-formed document.

#include "report/svg_plot.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace adaptune::report {
namespace {

TEST(NiceTicks, CoversTheRangeWithRoundSteps) {
  const auto t = NiceTicks(0.0, 24.5);
  ASSERT_GE(t.size(), 3u);
  EXPECT_LE(t.front(), 0.0);
  EXPECT_GE(t.back(), 24.5);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 5.0);
}

TEST(NiceTicks, HandlesAFlatRange) {
  const auto t = NiceTicks(0.1, 0.1);
  EXPECT_LT(t.front(), 0.1);
  EXPECT_GT(t.back(), 0.1);
}

TEST(RenderSvg, DrawsOnePolylinePerSeriesAndEscapesLabels) {
  Figure f;
  f.title = "a < b";
  f.panels.push_back({"y",
                      {{"one", {0, 1, 2}, {0, 1, 4}, "", false},
                       {"two", {0, 2}, {1, 1}, "", true}},
                      false});
  f.panels.push_back(
      {"log", {{"sse", {0, 1, 2}, {1, 1e-3, 1e-9}, "", false}}, true});
  const std::string svg = RenderSvg(f);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  size_t count = 0;
  for (size_t at = svg.find("<polyline"); at != std::string::npos;
       at = svg.find("<polyline", at + 1))
    ++count;
  EXPECT_EQ(count, 3u);
  EXPECT_THAT(svg, ::testing::HasSubstr("a &lt; b"));
  EXPECT_THAT(svg, ::testing::HasSubstr("1e-9"));
}

}  // namespace
}  // namespace adaptune::report
