// Line charts described without Qt, so that the CLI (`ropegrip experiment
// --out DIR`, the paper's Figs. 7–9) and the Qt studio share one description.
// The studio turns a ChartSpec into a live QChart with chart_builder.hpp; the
// CLI renders it straight to a PNG here. Rendering needs no display: without
// DISPLAY / WAYLAND_DISPLAY it uses Qt's offscreen platform.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace ropegrip::studio::charts {

struct ChartSeries {
  enum class Style { kLine, kDashed, kPoints };

  std::string name;  // legend text, with the unit if the chart mixes quantities
  std::vector<double> x, y;
  Style style = Style::kLine;
};

struct ChartSpec {
  std::string title, x_label, y_label;  // labels carry the unit: "time (s)"
  std::vector<ChartSeries> series;
  // Fixed y limits; an unset one follows the data with a 5 % margin.
  std::optional<double> y_min, y_max;
};

struct AxisRange {
  double min = 0.0, max = 1.0;
};

// Throws std::invalid_argument naming the series/field, the value and what
// was expected: no series, x/y of different sizes, a non-finite value or
// limit, y_min >= y_max. A series without points is valid (live views start
// empty).
void validate_chart_spec(const ChartSpec& spec);

// x: the data's range. y: the data's range plus 5 % each side, or y_min/y_max
// where given. A range without data, of zero width, or narrower than 1e-9 of
// its magnitude (flat data with rounding noise) is widened so that the axis
// can still be drawn.
AxisRange chart_x_range(const ChartSpec& spec);
AxisRange chart_y_range(const ChartSpec& spec);

// Renders one chart to a PNG file. Throws std::invalid_argument as
// validate_chart_spec does, and for a width/height outside 100..8000 px;
// std::runtime_error naming the path when the file cannot be written. Call it
// from the main thread: it creates the QApplication if there is none.
void render_chart_png(const ChartSpec& spec, const std::string& path, int width_px = 1200,
                      int height_px = 700);

// Several charts in one image, row by row, `columns` per row (e.g. the three
// fingers side by side); width_px × height_px is the whole image. Throws as
// render_chart_png does, and for an empty list or columns < 1.
void render_chart_grid_png(const std::vector<ChartSpec>& charts, int columns,
                           const std::string& path, int width_px, int height_px);

}  // namespace ropegrip::studio::charts
