#include "report/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>

namespace adaptune::report {
namespace {

// Ten colours told apart on screen and in print (matplotlib's tab10).
const char* kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                          "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                          "#bcbd22", "#17becf"};
constexpr int kPaletteSize = 10;

// A conservative width of one character of the 12 px sans-serif text: the
// legend and the margins are sized from it, so a label never runs out.
constexpr int kCharWidth = 7;

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", v);
  return buffer;
}

// A tick label: short, and exact for round numbers.
std::string TickText(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.4g", v);
  return buffer;
}

// Display width in characters (UTF-8 code points).
int Chars(const std::string& s) {
  int n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

// The round number (1, 2 or 5 times a power of ten) nearest to `step`.
double NiceNumber(double step) {
  const double exponent = std::floor(std::log10(step));
  const double fraction = step / std::pow(10.0, exponent);
  const double nice = fraction < 1.5 ? 1
                      : fraction < 3 ? 2
                      : fraction < 7 ? 5
                                     : 10;
  return nice * std::pow(10.0, exponent);
}

// One axis: its range in plotted units (log10 for a log axis) and labelled
// ticks at plotted positions.
struct Axis {
  bool log = false;
  double lo = 0.0, hi = 1.0;
  std::vector<std::pair<double, std::string>> ticks;
  double Transform(double v) const { return log ? std::log10(v) : v; }
  bool Plottable(double v) const { return std::isfinite(v) && (!log || v > 0); }
};

Axis MakeAxis(double lo, double hi, bool log,
              const std::vector<std::string>& names) {
  Axis a;
  a.log = log;
  if (!names.empty()) {
    a.lo = 0.5;
    a.hi = names.size() + 0.5;
    for (size_t k = 0; k < names.size(); ++k)
      a.ticks.emplace_back(static_cast<double>(k + 1), names[k]);
    return a;
  }
  if (!std::isfinite(lo)) {
    lo = log ? 0.1 : 0.0;
    hi = log ? 10.0 : 1.0;
  }
  if (log) {
    const auto values = LogTicks(lo, hi);
    a.lo = std::log10(std::min(lo, values.front()));
    a.hi = std::log10(std::max(hi, values.back()));
    if (!(a.hi > a.lo)) a.lo -= 0.5, a.hi += 0.5;
    for (double v : values) a.ticks.emplace_back(std::log10(v), TickText(v));
  } else {
    const auto values = NiceTicks(lo, hi);
    a.lo = values.front();
    a.hi = values.back();
    for (double v : values) a.ticks.emplace_back(v, TickText(v));
  }
  return a;
}

// The range of the values of `pick` (x or y) over the series, as plotted.
std::pair<double, double> Range(const std::vector<const Series*>& series,
                                bool use_x,
                                bool log) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Series* se : series) {
    for (double v : use_x ? se->x : se->y) {
      if (!std::isfinite(v) || (log && v <= 0.0)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  return {lo, hi};
}

// Colours of a panel's series: the given one unless an earlier series took
// it, else the next unused palette colour (beyond ten series, evenly spaced
// hues).
std::vector<std::string> PanelColors(const Panel& p) {
  std::vector<std::string> out;
  std::set<std::string> used;
  const size_t n = p.series.size();
  size_t next = 0;
  for (size_t k = 0; k < n; ++k) {
    std::string c = p.series[k].color;
    if (c.empty() || used.count(c) != 0) {
      if (n > static_cast<size_t>(kPaletteSize)) {
        char hsl[48];
        std::snprintf(hsl, sizeof(hsl), "hsl(%d, 70%%, 42%%)",
                      static_cast<int>(360.0 * k / n));
        c = hsl;
      } else {
        while (next < static_cast<size_t>(kPaletteSize) &&
               used.count(kPalette[next]) != 0)
          ++next;
        c = next < static_cast<size_t>(kPaletteSize) ? kPalette[next++]
                                                      : kPalette[k % 10];
      }
    }
    used.insert(c);
    out.push_back(c);
  }
  return out;
}

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!(hi > lo)) {
    const double pad = lo == 0.0 ? 1.0 : std::abs(lo) * 0.1;
    lo -= pad;
    hi += pad;
  }
  const double step = NiceNumber((hi - lo) / std::max(1, target - 1));
  const double first = std::floor(lo / step + 1e-9);
  const double last = std::ceil(hi / step - 1e-9);
  std::vector<double> ticks;
  for (double k = first; k <= last + 0.5; k += 1.0)
    ticks.push_back(k == 0.0 ? 0.0 : k * step);
  return ticks;
}

std::vector<double> LogTicks(double lo, double hi) {
  if (!(lo > 0.0) || !std::isfinite(lo)) lo = 1.0;
  if (!(hi >= lo) || !std::isfinite(hi)) hi = lo;
  const double e0 = std::floor(std::log10(lo) + 1e-12);
  const double e1 = std::ceil(std::log10(hi) - 1e-12);
  auto within = [&](double v) {
    return v >= lo * (1 - 1e-12) && v <= hi * (1 + 1e-12);
  };
  // Decades, thinned to at most ten labels.
  const int decades = static_cast<int>(e1 - e0) + 1;
  const int stride = std::max(1, (decades + 9) / 10);
  std::vector<double> out;
  for (double e = e0; e <= e1 + 0.5; e += stride) out.push_back(std::pow(10.0, e));
  int inside = 0;
  for (double v : out) inside += within(v) ? 1 : 0;
  if (inside >= 3) return out;
  // A narrow range: the decades around it, and 2x, 5x (then every multiple)
  // of each decade, keeping those within the data.
  for (const std::vector<double>& multiples :
       {std::vector<double>{2, 5}, std::vector<double>{2, 3, 4, 5, 6, 7, 8, 9}}) {
    std::vector<double> ticks;
    for (double e = e0; e <= e1 + 0.5; e += 1.0) {
      const double d = std::pow(10.0, e);
      ticks.push_back(d);
      for (double m : multiples) {
        if (within(m * d)) ticks.push_back(m * d);
      }
    }
    std::sort(ticks.begin(), ticks.end());
    ticks.erase(std::unique(ticks.begin(), ticks.end()), ticks.end());
    int n = 0;
    for (double v : ticks) n += within(v) ? 1 : 0;
    if (n >= 3) return ticks;
    out = ticks;
  }
  // Within less than one step of the multiples: round numbers at their
  // places on the log axis.
  std::vector<double> ticks;
  for (double v : NiceTicks(lo, hi, 5)) {
    if (v > 0.0) ticks.push_back(v);
  }
  return ticks;
}

std::string RenderSvg(const Figure& f) {
  const int n = static_cast<int>(f.panels.size());
  // The shared x axis over every panel without one of its own.
  std::vector<const Series*> shared_series;
  int last_shared = -1;
  for (int i = 0; i < n; ++i) {
    if (!f.panels[i].x_label.empty()) continue;
    last_shared = i;
    for (const auto& se : f.panels[i].series) shared_series.push_back(&se);
  }
  const auto [sx_lo, sx_hi] = Range(shared_series, true, f.log_x);
  const Axis shared_x = MakeAxis(sx_lo, sx_hi, f.log_x, {});

  std::vector<Axis> xs, ys;
  int tick_chars = 4, legend_chars = 0;
  for (const auto& p : f.panels) {
    std::vector<const Series*> series;
    for (const auto& se : p.series) {
      series.push_back(&se);
      legend_chars = std::max(legend_chars, Chars(se.label));
    }
    if (p.x_label.empty()) {
      xs.push_back(shared_x);
    } else {
      const auto [lo, hi] = Range(series, true, false);
      xs.push_back(MakeAxis(lo, hi, false, {}));
    }
    const auto [lo, hi] = Range(series, false, p.log_y);
    ys.push_back(MakeAxis(lo, hi, p.log_y, p.y_names));
    for (const auto& [v, text] : ys.back().ticks)
      tick_chars = std::max(tick_chars, Chars(text));
  }

  const int left = 30 + tick_chars * kCharWidth + 10, right = 24;
  const int plot_w = std::max(300, f.width - 78 - right);
  const int legend_w = legend_chars > 0 ? 36 + legend_chars * kCharWidth + 12 : 0;
  const int legend_x = left + plot_w + 16;
  const int width = legend_x + legend_w + right;
  const int top = f.title.empty() ? 16 : 44;
  // Each panel's plot area, and below it room for tick labels and an x label
  // where it has them.
  std::vector<int> y0(n), height(n);
  std::vector<bool> labels_x(n);
  int y = top;
  for (int i = 0; i < n; ++i) {
    const auto& p = f.panels[i];
    labels_x[i] = !p.x_label.empty() || i == last_shared;
    height[i] = std::max(
        f.panel_height, 12 + 18 * static_cast<int>(p.series.size()) + 8);
    y0[i] = y;
    y += height[i] + (labels_x[i] ? 58 : 26);
  }
  const int total_height = std::max(y, top + 60) - 4;

  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width
    << "\" height=\"" << total_height << "\" viewBox=\"0 0 " << width << " "
    << total_height << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  if (!f.title.empty()) {
    s << "<text x=\"" << width / 2
      << "\" y=\"26\" text-anchor=\"middle\" font-size=\"15\">"
      << Escape(f.title) << "</text>\n";
  }
  for (int i = 0; i < n; ++i) {
    const Panel& p = f.panels[i];
    const Axis& xa = xs[i];
    const Axis& ya = ys[i];
    const int h = height[i], top_i = y0[i];
    auto px = [&](double t) {
      return left + (t - xa.lo) / (xa.hi - xa.lo) * plot_w;
    };
    auto py = [&](double t) {
      return top_i + h - (t - ya.lo) / (ya.hi - ya.lo) * h;
    };
    s << "<clipPath id=\"area" << i << "\"><rect x=\"" << left << "\" y=\""
      << top_i << "\" width=\"" << plot_w << "\" height=\"" << h
      << "\"/></clipPath>\n";
    s << "<rect class=\"plot-area\" x=\"" << left << "\" y=\"" << top_i
      << "\" width=\"" << plot_w << "\" height=\"" << h
      << "\" fill=\"none\" stroke=\"#444\"/>\n";
    for (const auto& [t, text] : ya.ticks) {
      if (t < ya.lo - 1e-9 || t > ya.hi + 1e-9) continue;
      s << "<line x1=\"" << left << "\" x2=\"" << left + plot_w << "\" y1=\""
        << Num(py(t)) << "\" y2=\"" << Num(py(t)) << "\" stroke=\"#ddd\"/>\n";
      s << "<text class=\"tick-y\" x=\"" << left - 6 << "\" y=\""
        << Num(py(t) + 4) << "\" text-anchor=\"end\">" << Escape(text)
        << "</text>\n";
    }
    for (const auto& [t, text] : xa.ticks) {
      if (t < xa.lo - 1e-9 || t > xa.hi + 1e-9) continue;
      s << "<line x1=\"" << Num(px(t)) << "\" x2=\"" << Num(px(t))
        << "\" y1=\"" << top_i << "\" y2=\"" << top_i + h
        << "\" stroke=\"#eee\"/>\n";
      if (labels_x[i]) {
        s << "<text class=\"tick-x\" x=\"" << Num(px(t)) << "\" y=\""
          << top_i + h + 16 << "\" text-anchor=\"middle\">" << Escape(text)
          << "</text>\n";
      }
    }
    if (labels_x[i]) {
      const std::string& label = p.x_label.empty() ? f.x_label : p.x_label;
      s << "<text x=\"" << left + plot_w / 2 << "\" y=\"" << top_i + h + 38
        << "\" text-anchor=\"middle\">" << Escape(label) << "</text>\n";
    }
    s << "<text transform=\"translate(16," << top_i + h / 2
      << ") rotate(-90)\" text-anchor=\"middle\">" << Escape(p.y_label)
      << "</text>\n";
    const auto colors = PanelColors(p);
    // Dashed series (references, desired trajectories) are drawn last, so a
    // solid line that follows them exactly does not hide them.
    std::vector<size_t> order;
    for (size_t k = 0; k < p.series.size(); ++k)
      if (!p.series[k].dashed) order.push_back(k);
    for (size_t k = 0; k < p.series.size(); ++k)
      if (p.series[k].dashed) order.push_back(k);
    for (size_t k : order) {
      const Series& se = p.series[k];
      // One path per series; a point that cannot be drawn (NaN, <= 0 on a
      // log axis) breaks the line instead of being bridged.
      s << "<path class=\"series\" clip-path=\"url(#area" << i
        << ")\" fill=\"none\" stroke=\"" << colors[k]
        << "\" stroke-width=\"1.5\""
        << (se.dashed ? " stroke-dasharray=\"6 4\"" : "") << " d=\"";
      bool pen_down = false;
      // More points than pixel columns: each run of points within one column
      // is drawn as its first, lowest, highest and last point, which keeps
      // the envelope and keeps the file small.
      const size_t n_points = std::min(se.x.size(), se.y.size());
      const bool thin = n_points > static_cast<size_t>(4 * plot_w);
      struct Run {
        int column = -1;
        double first_x = 0, first_y = 0, last_x = 0, last_y = 0;
        double lo_x = 0, lo_y = 0, hi_x = 0, hi_y = 0;
      } run;
      auto point = [&](double x, double y) {
        s << (pen_down ? "L" : "M") << Num(x) << "," << Num(y) << " ";
        pen_down = true;
      };
      auto flush = [&] {
        if (run.column < 0) return;
        point(run.first_x, run.first_y);
        const bool lo_first = run.lo_x <= run.hi_x;
        point(lo_first ? run.lo_x : run.hi_x, lo_first ? run.lo_y : run.hi_y);
        point(lo_first ? run.hi_x : run.lo_x, lo_first ? run.hi_y : run.lo_y);
        point(run.last_x, run.last_y);
        run.column = -1;
      };
      for (size_t j = 0; j < n_points; ++j) {
        if (!ya.Plottable(se.y[j]) || !xa.Plottable(se.x[j])) {
          flush();
          pen_down = false;
          continue;
        }
        const double x = px(xa.Transform(se.x[j])),
                     y = py(ya.Transform(se.y[j]));
        if (!thin) {
          point(x, y);
          continue;
        }
        const int column = static_cast<int>(std::floor(x));
        if (column != run.column) {
          flush();
          run = {column, x, y, x, y, x, y, x, y};
        }
        run.last_x = x;
        run.last_y = y;
        if (y > run.lo_y) run.lo_x = x, run.lo_y = y;  // SVG y grows downwards
        if (y < run.hi_y) run.hi_x = x, run.hi_y = y;
      }
      flush();
      s << "\"/>\n";
    }
    if (!p.series.empty() && legend_w > 0) {
      const int lh = 12 + 18 * static_cast<int>(p.series.size());
      s << "<rect class=\"legend\" x=\"" << legend_x << "\" y=\"" << top_i
        << "\" width=\"" << legend_w << "\" height=\"" << lh
        << "\" fill=\"white\" stroke=\"#ccc\"/>\n";
      for (size_t k = 0; k < p.series.size(); ++k) {
        const Series& se = p.series[k];
        const int ly = top_i + 20 + static_cast<int>(k) * 18;
        s << "<line x1=\"" << legend_x + 8 << "\" x2=\"" << legend_x + 32
          << "\" y1=\"" << ly - 4 << "\" y2=\"" << ly - 4 << "\" stroke=\""
          << colors[k] << "\" stroke-width=\"2\""
          << (se.dashed ? " stroke-dasharray=\"6 4\"" : "") << "/>\n";
        s << "<text x=\"" << legend_x + 38 << "\" y=\"" << ly << "\">"
          << Escape(se.label) << "</text>\n";
      }
    }
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace adaptune::report
