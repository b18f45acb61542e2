#include "report/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace adaptune::report {
namespace {

const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c",
                          "#ff7f0e", "#9467bd", "#8c564b"};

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

std::string RenderSvg(const Figure& f) {
  const int left = 78, right = 24, top = f.title.empty() ? 16 : 40, gap = 36,
            bottom = 48;
  const int plot_w = f.width - left - right;
  const int n = std::max<int>(1, static_cast<int>(f.panels.size()));
  const int height = top + n * f.panel_height + (n - 1) * gap + bottom;
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << f.width
    << "\" height=\"" << height << "\" viewBox=\"0 0 " << f.width << " "
    << height << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  if (!f.title.empty()) {
    s << "<text x=\"" << f.width / 2
      << "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">"
      << Escape(f.title) << "</text>\n";
  }
  // Shared x range.
  auto tx = [&](double x) { return f.log_x ? std::log10(x) : x; };
  auto x_ok = [&](double x) { return std::isfinite(x) && (!f.log_x || x > 0); };
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;
  for (const auto& p : f.panels) {
    for (const auto& se : p.series) {
      for (double x : se.x) {
        if (x_ok(x)) x_lo = std::min(x_lo, tx(x)), x_hi = std::max(x_hi, tx(x));
      }
    }
  }
  if (!std::isfinite(x_lo)) x_lo = 0.0, x_hi = 1.0;
  std::vector<double> xt;
  if (f.log_x) {  // decades
    for (double e = std::floor(x_lo); e <= std::ceil(x_hi); e += 1.0)
      xt.push_back(e);
    if (xt.size() < 2) xt.push_back(xt.back() + 1.0);
  } else {
    xt = NiceTicks(x_lo, x_hi);
  }
  x_lo = xt.front();
  x_hi = xt.back();
  auto px = [&](double x) {
    return left + (tx(x) - x_lo) / (x_hi - x_lo) * plot_w;
  };
  // Tick positions are in transformed units; place them directly.
  auto px_tick = [&](double t) {
    return left + (t - x_lo) / (x_hi - x_lo) * plot_w;
  };

  for (int i = 0; i < static_cast<int>(f.panels.size()); ++i) {
    const Panel& p = f.panels[i];
    const int y0 = top + i * (f.panel_height + gap);
    auto tr = [&](double y) { return p.log_y ? std::log10(y) : y; };
    double y_lo = std::numeric_limits<double>::infinity(), y_hi = -y_lo;
    for (const auto& se : p.series) {
      for (double y : se.y) {
        if (!std::isfinite(y) || (p.log_y && y <= 0.0)) continue;
        y_lo = std::min(y_lo, tr(y));
        y_hi = std::max(y_hi, tr(y));
      }
    }
    if (!std::isfinite(y_lo)) y_lo = 0.0, y_hi = 1.0;
    std::vector<double> yt;
    if (p.log_y) {
      for (double e = std::floor(y_lo); e <= std::ceil(y_hi); e += 1.0)
        yt.push_back(e);
      if (yt.size() < 2) yt.push_back(yt.back() + 1.0);
    } else {
      yt = NiceTicks(y_lo, y_hi);
    }
    const double lo = yt.front(), hi = yt.back();
    auto py = [&](double y) {
      return y0 + f.panel_height - (y - lo) / (hi - lo) * f.panel_height;
    };
    s << "<rect x=\"" << left << "\" y=\"" << y0 << "\" width=\"" << plot_w
      << "\" height=\"" << f.panel_height
      << "\" fill=\"none\" stroke=\"#444\"/>\n";
    for (double t : yt) {
      s << "<line x1=\"" << left << "\" x2=\"" << left + plot_w << "\" y1=\""
        << Num(py(t)) << "\" y2=\"" << Num(py(t)) << "\" stroke=\"#ddd\"/>\n";
      s << "<text x=\"" << left - 6 << "\" y=\"" << Num(py(t) + 4)
        << "\" text-anchor=\"end\">" << (p.log_y ? "1e" + Num(t) : Num(t))
        << "</text>\n";
    }
    for (double t : xt) {
      s << "<line x1=\"" << Num(px_tick(t)) << "\" x2=\"" << Num(px_tick(t))
        << "\" y1=\"" << y0 << "\" y2=\"" << y0 + f.panel_height
        << "\" stroke=\"#eee\"/>\n";
      if (i + 1 == static_cast<int>(f.panels.size())) {
        s << "<text x=\"" << Num(px_tick(t)) << "\" y=\""
          << y0 + f.panel_height + 16 << "\" text-anchor=\"middle\">"
          << (f.log_x ? "1e" + Num(t) : Num(t)) << "</text>\n";
      }
    }
    s << "<text transform=\"translate(16," << y0 + f.panel_height / 2
      << ") rotate(-90)\" text-anchor=\"middle\">" << Escape(p.y_label)
      << "</text>\n";
    for (size_t k = 0; k < p.series.size(); ++k) {
      const Series& se = p.series[k];
      const std::string color = se.color.empty() ? kPalette[k % 6] : se.color;
      s << "<polyline fill=\"none\" stroke=\"" << color
        << "\" stroke-width=\"1.5\""
        << (se.dashed ? " stroke-dasharray=\"6 4\"" : "") << " points=\"";
      for (size_t j = 0; j < se.x.size() && j < se.y.size(); ++j) {
        if (!std::isfinite(se.y[j]) || (p.log_y && se.y[j] <= 0.0)) continue;
        if (!x_ok(se.x[j])) continue;
        s << Num(px(se.x[j])) << "," << Num(py(tr(se.y[j]))) << " ";
      }
      s << "\"/>\n";
      const int ly = y0 + 16 + static_cast<int>(k) * 16;
      s << "<line x1=\"" << left + plot_w - 150 << "\" x2=\""
        << left + plot_w - 126 << "\" y1=\"" << ly - 4 << "\" y2=\"" << ly - 4
        << "\" stroke=\"" << color << "\" stroke-width=\"2\""
        << (se.dashed ? " stroke-dasharray=\"6 4\"" : "") << "/>\n";
      s << "<text x=\"" << left + plot_w - 120 << "\" y=\"" << ly << "\">"
        << Escape(se.label) << "</text>\n";
    }
  }
  s << "<text x=\"" << left + plot_w / 2 << "\" y=\"" << height - 12
    << "\" text-anchor=\"middle\">" << Escape(f.x_label) << "</text>\n";
  s << "</svg>\n";
  return s.str();
}

}  // namespace adaptune::report
