#pragma once
// Line charts as standalone SVG text. adaptune draws its own plots: SVG is
// plain text, so a plot needs no plotting library, no display and no fonts at
// run time, opens in any browser, diffs in version control, and a test can read
// it back. Panels are stacked vertically; they share the figure's x axis unless
// a panel names its own.
//
// Made to go into a report as it is: each panel's legend sits in a column to
// the right of its plot area (never over the data, never clipped: the figure
// widens to fit the longest label), every series of a panel has its own colour,
// a log axis always carries at least three labelled ticks, and categorical axes
// (scenario segments) are labelled by name. The plot areas, legends and tick
// labels carry classes (plot-area, legend, tick-x, tick-y) so that tests can
// check the geometry.

#include <string>
#include <utility>
#include <vector>

namespace adaptune::report {

struct Series {
  std::string label;
  std::vector<double> x, y;
  /// Any SVG colour; empty, or one an earlier series of the panel already
  /// has, picks the next unused colour of the palette.
  std::string color;
  bool dashed = false;
};

struct Panel {
  Panel() = default;
  Panel(std::string label, std::vector<Series> lines, bool log = false)
      : y_label(std::move(label)), series(std::move(lines)), log_y(log) {}
  std::string y_label;
  std::vector<Series> series;
  bool log_y = false;  // logarithmic y axis (values <= 0 are skipped)
  /// Non-empty: the panel has an x axis of its own, with this label (the
  /// figure's x_label and log_x are for the panels that share one).
  std::string x_label;
  /// Non-empty: y is categorical, value k (1, 2, ...) is labelled names[k-1].
  std::vector<std::string> y_names;
};

struct Figure {
  std::string title;
  std::string x_label;
  std::vector<Panel> panels;
  bool log_x = false;  // logarithmic x axis, shared (values <= 0 are skipped)
  int width = 860;     // of the plot areas plus margins; a legend adds to it
  int panel_height = 260;
};

std::string RenderSvg(const Figure& figure);

/// Round tick positions covering [lo, hi], about `target` of them (the "nice
/// numbers" rule).
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

/// Tick values (not logarithms) for a log axis over [lo, hi] (both > 0): the
/// decades, and, where fewer than three of them fall in the range, 2 and 5
/// times each decade, then every multiple, then round linear steps, so that at
/// least three are labelled.
/// Thinned to at most 10 labelled decades.
std::vector<double> LogTicks(double lo, double hi);

}  // namespace adaptune::report
