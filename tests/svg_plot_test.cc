// The SVG plotter: tick choice, a well-formed document, and a figure that goes
// into a report as it is (legends off the data, labelled ticks, colours).

#include "report/svg_plot.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "test_utilities/svg_geometry.h"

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

int Inside(const std::vector<double>& ticks, double lo, double hi) {
  int n = 0;
  for (double t : ticks) n += (t >= lo * (1 - 1e-12) && t <= hi * (1 + 1e-12));
  return n;
}

TEST(LogTicks, LabelsAtLeastThreeTicksWithinAnyRange) {
  // Many decades, one decade, less than a decade, a few per cent.
  for (const auto& [lo, hi] :
       std::vector<std::pair<double, double>>{{1e-27, 10.0},
                                              {0.1, 1.0},
                                              {0.04, 3.0},
                                              {0.34, 0.51},
                                              {2.0, 2.1},
                                              {7e-5, 9e-5}}) {
    const auto t = LogTicks(lo, hi);
    EXPECT_GE(Inside(t, lo, hi), 3) << lo << " .. " << hi;
    EXPECT_LE(t.size(), 16u) << lo << " .. " << hi;
    for (double v : t) EXPECT_GT(v, 0.0);
  }
}

TEST(LogTicks, AddsTwoAndFiveTimesTheDecadesThenEveryMultiple) {
  // 0.15 .. 2.5 holds one decade: 2x and 5x add 0.2, 0.5 and 2.
  EXPECT_THAT(LogTicks(0.15, 2.5),
              ::testing::ElementsAre(0.1, 0.2, 0.5, 1.0, 2.0, 10.0));
  // 0.15 .. 0.6 holds none, and only 0.2 and 0.5: every multiple then.
  const auto t = LogTicks(0.15, 0.6);
  ASSERT_EQ(t.size(), 7u);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(t[k + 1], 0.2 + 0.1 * k, 1e-15);
}

TEST(LogTicks, ThinsManyDecadesToAtMostTenLabels) {
  const auto t = LogTicks(1e-30, 1.0);
  EXPECT_LE(t.size(), 11u);
  EXPECT_DOUBLE_EQ(std::log10(t[1]) - std::log10(t[0]), 4.0);
}

TEST(RenderSvg, DrawsOnePathPerSeriesAndEscapesLabels) {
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
  for (size_t at = svg.find("class=\"series\""); at != std::string::npos;
       at = svg.find("class=\"series\"", at + 1))
    ++count;
  EXPECT_EQ(count, 3u);
  EXPECT_THAT(svg, ::testing::HasSubstr("a &lt; b"));
  EXPECT_THAT(svg, ::testing::HasSubstr(">1e-09<"));
  test::ExpectReportReady(svg);
}

TEST(RenderSvg, ALongLegendWidensTheFigureInsteadOfCoveringTheData) {
  Figure f;
  const std::string label(120, 'w');
  f.panels.push_back({"y", {{label, {0, 1}, {0, 1}, "", false}}, false});
  const std::string svg = RenderSvg(f);
  const auto g = test::ParseSvg(svg);
  ASSERT_EQ(g.legends.size(), 1u);
  EXPECT_GE(g.legends[0].w, 120 * 7);
  test::ExpectReportReady(svg);
}

TEST(RenderSvg, GivesEverySeriesOfAPanelItsOwnColour) {
  Figure f;
  Panel p{"y", {}, false};
  for (int k = 0; k < 14; ++k)
    p.series.push_back({std::string("s").append(std::to_string(k)),
                        {0, 1},
                        {0.0 + k, 1.0 + k},
                        k < 3 ? "#1f77b4" : "",
                        false});
  f.panels.push_back(p);
  test::ExpectReportReady(RenderSvg(f));
}

TEST(RenderSvg, APanelWithItsOwnAxisLabelsItsTicks) {
  Figure f;
  f.x_label = "repetition";
  f.panels.push_back({"sse", {{"sse", {0, 10}, {1, 1e-20}, "", false}}, true});
  Panel tracking{"y", {{"y", {0.0, 0.5, 2.0}, {0, 1, 2}, "", false}}, false};
  tracking.x_label = "t (s)";
  f.panels.push_back(tracking);
  const std::string svg = RenderSvg(f);
  test::ExpectReportReady(svg, /*x_axes=*/2);
  EXPECT_THAT(svg, ::testing::HasSubstr(">t (s)<"));
  EXPECT_THAT(svg, ::testing::HasSubstr(">repetition<"));
}

TEST(RenderSvg, ACategoricalAxisIsLabelledByName) {
  Figure f;
  Panel regions{"region", {{"used", {0, 1, 2}, {1, 2, 3}, "", false}}, false};
  regions.y_names = {"nominal", "fast reference", "vibration"};
  f.panels.push_back(regions);
  const std::string svg = RenderSvg(f);
  test::ExpectReportReady(svg);
  for (const char* name : {">nominal<", ">fast reference<", ">vibration<"})
    EXPECT_THAT(svg, ::testing::HasSubstr(name));
}

TEST(RenderSvg, APointThatCannotBeDrawnBreaksTheLine) {
  Figure f;
  f.panels.push_back(
      {"y", {{"y", {0, 1, 2, 3}, {1, NAN, 2, 3}, "", false}}, false});
  const std::string svg = RenderSvg(f);
  const auto d = svg.substr(svg.find(" d=\""));
  EXPECT_EQ(std::count(d.begin(), d.begin() + d.find("\"/>"), 'M'), 2);
}

}  // namespace
}  // namespace adaptune::report
