// The Qt side of chart_spec.hpp: one ChartSpec → one styled QChart. The PNG
// renderer and the studio's live views both build their charts here, so that
// a figure from `ropegrip experiment` looks like the studio's view of it.
#pragma once

#include <QtCharts/QChart>
#include <QtGui/QColor>

#include "ropegrip/studio/charts/chart_spec.hpp"

class QObject;

namespace ropegrip::studio::charts {

// The chart holds, in spec order, one QLineSeries (kLine, kDashed) or
// QScatterSeries (kPoints) per ChartSeries, all attached to one QValueAxis
// pair (bottom x, left y) with the ranges of chart_x_range / chart_y_range.
// The studio may append points to these series and reset the axis ranges.
// Owned by `parent` if given, else by the caller (or by the QGraphicsScene /
// QChartView it is put into). Throws as validate_chart_spec does. Needs a
// QApplication.
QChart* build_chart(const ChartSpec& spec, QObject* parent = nullptr);

// Puts `spec`'s points and series names into a chart made by build_chart
// from a spec with as many series (the studio's live views, at every
// refresh), and, if `update_ranges`, the axis ranges and ticks of
// chart_x_range / chart_y_range (off while the user has zoomed). Throws
// std::invalid_argument as validate_chart_spec does, and naming both counts
// when the series counts differ.
void update_chart(QChart* chart, const ChartSpec& spec, bool update_ranges = true);

// The colour of the series at `index`: distinct for the first 8, then
// repeating (Okabe–Ito, readable for colour-blind readers and in print).
QColor series_colour(int index);

}  // namespace ropegrip::studio::charts
