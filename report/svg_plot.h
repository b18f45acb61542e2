#pragma once
// Line charts as standalone SVG text. adaptune draws its own plots: SVG is
// plain text, so a plot needs no plotting library, no display and no fonts at
// run time, opens in any browser, diffs in version control, and a test can read
// it back. Panels are stacked vertically and share the x axis.

#include <string>
#include <vector>

namespace adaptune::report {

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::string color;  // any SVG colour; empty picks one from the palette
  bool dashed = false;
};

struct Panel {
  std::string y_label;
  std::vector<Series> series;
  bool log_y = false;  // logarithmic y axis (values <= 0 are skipped)
};

struct Figure {
  std::string title;
  std::string x_label;
  std::vector<Panel> panels;
  bool log_x = false;  // logarithmic x axis, shared (values <= 0 are skipped)
  int width = 860;
  int panel_height = 260;
};

std::string RenderSvg(const Figure& figure);

/// Round tick positions covering [lo, hi], about `target` of them (the "nice
/// numbers" rule).
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

}  // namespace adaptune::report
