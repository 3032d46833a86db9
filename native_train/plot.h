// plot.h: loss curves as a self-contained SVG (no plotting dependency).
#pragma once

#include <string>
#include <vector>

#include "status.h"

namespace mg {

struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
};
// A grid of small line charts, one per series, each with its own y range.
std::string plot_svg(const std::string& title, const std::vector<PlotSeries>& series, int columns = 3);
// Reads a training log CSV (header row, then numbers) and plots every column
// after "iter" and "seconds" against iter.
Status plot_losses_svg(const std::string& csv, std::string* svg);

}  // namespace mg
