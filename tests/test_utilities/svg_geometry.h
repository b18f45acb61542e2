#pragma once
// Reads back the geometry of an SVG figure from report/svg_plot.cc (its
// classes plot-area, legend, tick-x, tick-y and series) and checks that it
// can go into a report as it is: legends inside the figure and off every plot
// area, at least three labelled ticks on each axis, one colour per series of
// a panel.

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace adaptune::test {

struct Box {
  double x = 0, y = 0, w = 0, h = 0;
  bool Overlaps(const Box& o) const {
    return x < o.x + o.w && o.x < x + w && y < o.y + o.h && o.y < y + h;
  }
};

struct SvgGeometry {
  double width = 0, height = 0;
  std::vector<Box> plot_areas, legends;
  // (x, y) of each tick label.
  std::vector<std::pair<double, double>> tick_x, tick_y;
  // The stroke colours of the series drawn after each plot area.
  std::vector<std::vector<std::string>> colors;
};

// The value of attribute `name` in one element's text ("" when absent).
// Plain scanning: a path's data can be far too long for std::regex.
inline std::string AttributeText(const std::string& element,
                                 const std::string& name) {
  const std::string key = " " + name + "=\"";
  const auto at = element.find(key);
  if (at == std::string::npos) return "";
  const auto start = at + key.size();
  return element.substr(start, element.find('"', start) - start);
}

inline double Attribute(const std::string& element, const std::string& name) {
  const std::string text = AttributeText(element, name);
  return text.empty() ? -1e300 : std::stod(text);
}

inline SvgGeometry ParseSvg(const std::string& svg) {
  SvgGeometry g;
  for (size_t at = svg.find('<'); at != std::string::npos;
       at = svg.find('<', at + 1)) {
    const size_t end = svg.find('>', at);
    if (end == std::string::npos) break;
    const std::string e = svg.substr(at, end - at + 1);
    if (e.rfind("<svg", 0) == 0) {
      std::istringstream box(AttributeText(e, "viewBox"));
      double x0 = 0, y0 = 0;
      box >> x0 >> y0 >> g.width >> g.height;
      continue;
    }
    const std::string cls = AttributeText(e, "class");
    auto box = [&] {
      return Box{Attribute(e, "x"), Attribute(e, "y"), Attribute(e, "width"),
                 Attribute(e, "height")};
    };
    if (cls == "plot-area") {
      g.plot_areas.push_back(box());
      g.colors.emplace_back();
    } else if (cls == "legend") {
      g.legends.push_back(box());
    } else if (cls == "tick-x") {
      g.tick_x.emplace_back(Attribute(e, "x"), Attribute(e, "y"));
    } else if (cls == "tick-y") {
      g.tick_y.emplace_back(Attribute(e, "x"), Attribute(e, "y"));
    } else if (cls == "series" && !g.colors.empty()) {
      g.colors.back().push_back(AttributeText(e, "stroke"));
    }
    at = end;
  }
  return g;
}

/// Checks the figure as a reader of a report needs it. `x_axes` is how many
/// panels carry labelled x ticks (the bottom one of those sharing an axis and
/// every one with its own).
inline void ExpectReportReady(const std::string& svg, int x_axes = 1) {
  const SvgGeometry g = ParseSvg(svg);
  ASSERT_GT(g.width, 0);
  ASSERT_FALSE(g.plot_areas.empty());
  const Box figure{0, 0, g.width, g.height};
  for (const Box& legend : g.legends) {
    EXPECT_GE(legend.x, 0);
    EXPECT_GE(legend.y, 0);
    EXPECT_LE(legend.x + legend.w, g.width) << "a legend is clipped";
    EXPECT_LE(legend.y + legend.h, g.height) << "a legend is clipped";
    EXPECT_TRUE(legend.Overlaps(figure));
    for (const Box& area : g.plot_areas)
      EXPECT_FALSE(legend.Overlaps(area)) << "a legend covers the data";
  }
  for (size_t i = 0; i < g.plot_areas.size(); ++i) {
    const Box& a = g.plot_areas[i];
    int y_labels = 0;
    for (const auto& [x, y] : g.tick_y)
      y_labels += (x < a.x && y >= a.y - 2 && y <= a.y + a.h + 6) ? 1 : 0;
    EXPECT_GE(y_labels, 3) << "panel " << i + 1 << " has " << y_labels
                           << " labelled y ticks";
    const std::set<std::string> distinct(g.colors[i].begin(),
                                         g.colors[i].end());
    EXPECT_EQ(distinct.size(), g.colors[i].size())
        << "panel " << i + 1 << " gives two series one colour";
  }
  std::map<double, int> x_labels_by_row;
  for (const auto& [x, y] : g.tick_x) ++x_labels_by_row[y];
  int rows = 0;
  for (const auto& [y, count] : x_labels_by_row) {
    EXPECT_GE(count, 3) << "an x axis with " << count << " labelled ticks";
    ++rows;
  }
  EXPECT_EQ(rows, x_axes);
}

}  // namespace adaptune::test
