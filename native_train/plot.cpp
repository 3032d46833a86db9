#include "plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace mg {

std::string plot_svg(const std::string& title, const std::vector<PlotSeries>& series, int columns) {
  const int pw = 300, ph = 180, pad = 40;
  int rows = (static_cast<int>(series.size()) + columns - 1) / columns;
  int W = columns * pw, H = rows * ph + 30;
  std::string s;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" font-family=\"sans-serif\" font-size=\"11\">\n"
                "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n<text x=\"8\" y=\"20\" font-size=\"15\">%s</text>\n",
                W, H, title.c_str());
  s += buf;
  for (size_t k = 0; k < series.size(); ++k) {
    const PlotSeries& p = series[k];
    int ox = static_cast<int>(k % columns) * pw, oy = 30 + static_cast<int>(k / columns) * ph;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (size_t i = 0; i < p.x.size(); ++i) {
      if (!std::isfinite(p.y[i])) continue;
      x0 = std::min(x0, p.x[i]);
      x1 = std::max(x1, p.x[i]);
      y0 = std::min(y0, p.y[i]);
      y1 = std::max(y1, p.y[i]);
    }
    if (!(x1 > x0)) x1 = x0 + 1;
    if (!(y1 > y0)) { y1 += 0.5; y0 -= 0.5; }
    std::snprintf(buf, sizeof buf,
                  "<g transform=\"translate(%d,%d)\"><rect x=\"%d\" y=\"10\" width=\"%d\" height=\"%d\" fill=\"none\" stroke=\"#999\"/>"
                  "<text x=\"%d\" y=\"8\">%s</text><text x=\"2\" y=\"18\">%.3g</text><text x=\"2\" y=\"%d\">%.3g</text>"
                  "<text x=\"%d\" y=\"%d\">%.0f</text><text x=\"%d\" y=\"%d\" text-anchor=\"end\">%.0f</text>\n<polyline fill=\"none\" stroke=\"#1f77b4\" points=\"",
                  ox, oy, pad, pw - pad - 8, ph - 40, pad, p.name.c_str(), y1, ph - 30, y0, pad, ph - 18, x0, pw - 8, ph - 18, x1);
    s += buf;
    // At most ~600 points per chart: average bins of the series.
    size_t n = p.x.size(), bin = std::max<size_t>(1, n / 600);
    for (size_t i = 0; i < n; i += bin) {
      double sx = 0, sy = 0;
      size_t c = 0;
      for (size_t j = i; j < std::min(n, i + bin); ++j)
        if (std::isfinite(p.y[j])) { sx += p.x[j]; sy += p.y[j]; ++c; }
      if (!c) continue;
      double px = pad + (sx / c - x0) / (x1 - x0) * (pw - pad - 8), py = 10 + (1 - (sy / c - y0) / (y1 - y0)) * (ph - 40);
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", px, py);
      s += buf;
    }
    s += "\"/></g>\n";
  }
  s += "</svg>\n";
  return s;
}

Status plot_losses_svg(const std::string& csv, std::string* svg) {
  std::istringstream in(csv);
  std::string line;
  if (!std::getline(in, line)) return Status::error("empty log");
  std::vector<std::string> cols;
  std::stringstream hs(line);
  std::string c;
  while (std::getline(hs, c, ',')) cols.push_back(c);
  if (cols.size() < 3 || cols[0] != "iter") return Status::error("log has no 'iter' column");
  std::vector<PlotSeries> series(cols.size() - 2);
  for (size_t k = 2; k < cols.size(); ++k) series[k - 2].name = cols[k];
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ls(line);
    while (std::getline(ls, c, ',')) v.push_back(std::atof(c.c_str()));
    if (v.size() != cols.size()) continue;
    for (size_t k = 2; k < cols.size(); ++k) {
      series[k - 2].x.push_back(v[0]);
      series[k - 2].y.push_back(v[k]);
    }
  }
  *svg = plot_svg("training losses (x: iteration)", series);
  return Status();
}

}  // namespace mg
