#include "ropegrip/studio/charts/chart_builder.hpp"

#include <QtCharts/QLineSeries>
#include <QtCharts/QScatterSeries>
#include <QtCharts/QValueAxis>
#include <QtCore/QList>
#include <QtCore/QPointF>
#include <QtGui/QFont>
#include <QtGui/QPen>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace ropegrip::studio::charts {
namespace {

std::string describe(double value) {
  std::ostringstream out;
  out.precision(10);
  out << value;
  return out.str();
}

std::string series_label(const ChartSpec& spec, std::size_t i) {
  return "series[" + std::to_string(i) + "] \"" + spec.series[i].name + "\"";
}

void check_finite(const ChartSpec& spec, std::size_t i, const char* axis,
                  const std::vector<double>& values) {
  for (std::size_t k = 0; k < values.size(); ++k) {
    if (!std::isfinite(values[k])) {
      throw std::invalid_argument(series_label(spec, i) + ": " + axis + "[" + std::to_string(k) +
                                  "] = " + describe(values[k]) + "; expected a finite value");
    }
  }
}

// min/max over every finite value of x (or y) in every series.
AxisRange data_range(const ChartSpec& spec, bool y, bool* any) {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (const ChartSeries& s : spec.series) {
    for (double v : y ? s.y : s.x) {
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  *any = lo <= hi;
  return *any ? AxisRange{lo, hi} : AxisRange{};
}

// Half-width of the axis around a single value, so that it stays visible.
double flat_pad(double v) {
  return v != 0.0 ? 0.05 * std::abs(v) : 1.0;
}

// Zero width, or so narrow for its magnitude that an axis cannot resolve it
// (ticks would fall within the values' rounding): drawn as flat.
bool too_narrow(AxisRange r) {
  return !(r.max - r.min > 1e-9 * std::max(std::abs(r.min), std::abs(r.max)));
}

// 1, 2 or 5 × 10^k, the smallest such step that gives at most ~6 intervals.
double nice_step(double span) {
  const double raw = span / 6.0;
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * decade >= raw) return m * decade;
  }
  return 10.0 * decade;
}

QFont font_pt(int point_size, bool bold = false) {
  QFont f;
  f.setPointSize(point_size);
  f.setBold(bold);
  return f;
}

void set_axis_range(QValueAxis* axis, AxisRange range) {
  axis->setRange(range.min, range.max);
  // The range stays the data's; the ticks fall on round numbers inside it.
  const double step = nice_step(range.max - range.min);
  const double magnitude = std::max(std::abs(range.min), std::abs(range.max));
  if (!std::isfinite(step) || !(step > 1e-9 * magnitude)) {
    // A step near the values' resolution would never advance Qt's tick loop.
    axis->setTickType(QValueAxis::TicksFixed);
    axis->setTickCount(5);
    return;
  }
  axis->setTickType(QValueAxis::TicksDynamic);
  axis->setTickAnchor(std::ceil(range.min / step) * step);
  axis->setTickInterval(step);
}

QValueAxis* make_axis(const std::string& label, AxisRange range) {
  auto* axis = new QValueAxis;
  axis->setTitleText(QString::fromStdString(label));
  axis->setTitleFont(font_pt(12));
  axis->setLabelsFont(font_pt(11));
  set_axis_range(axis, range);
  axis->setLabelFormat("%g");
  axis->setGridLineColor(QColor(0xdd, 0xdd, 0xdd));
  return axis;
}

void set_points(QXYSeries* series, const ChartSeries& spec) {
  series->setName(QString::fromStdString(spec.name));
  QList<QPointF> points;
  points.reserve(static_cast<qsizetype>(spec.x.size()));
  for (std::size_t k = 0; k < spec.x.size(); ++k) points.append(QPointF(spec.x[k], spec.y[k]));
  series->replace(points);
}

QXYSeries* make_series(const ChartSeries& spec, QColor colour) {
  QXYSeries* series = nullptr;
  if (spec.style == ChartSeries::Style::kPoints) {
    auto* scatter = new QScatterSeries;
    scatter->setMarkerShape(QScatterSeries::MarkerShapeCircle);
    scatter->setMarkerSize(7.0);
    scatter->setColor(colour);
    scatter->setBorderColor(colour);
    series = scatter;
  } else {
    auto* line = new QLineSeries;
    QPen pen(colour);
    pen.setWidthF(2.5);
    pen.setStyle(spec.style == ChartSeries::Style::kDashed ? Qt::DashLine : Qt::SolidLine);
    line->setPen(pen);
    series = line;
  }
  set_points(series, spec);
  return series;
}

}  // namespace

void validate_chart_spec(const ChartSpec& spec) {
  if (spec.series.empty()) {
    throw std::invalid_argument("chart \"" + spec.title +
                                "\": series is empty; expected at least one series");
  }
  for (std::size_t i = 0; i < spec.series.size(); ++i) {
    const ChartSeries& s = spec.series[i];
    if (s.x.size() != s.y.size()) {
      throw std::invalid_argument(series_label(spec, i) + ": x has " + std::to_string(s.x.size()) +
                                  " values but y has " + std::to_string(s.y.size()) +
                                  "; expected x and y of equal size");
    }
    check_finite(spec, i, "x", s.x);
    check_finite(spec, i, "y", s.y);
  }
  for (const auto& [field, limit] :
       {std::pair{"y_min", spec.y_min}, std::pair{"y_max", spec.y_max}}) {
    if (limit && !std::isfinite(*limit)) {
      throw std::invalid_argument("chart \"" + spec.title + "\": " + field + " = " +
                                  describe(*limit) + "; expected a finite value");
    }
  }
  if (spec.y_min && spec.y_max && !(*spec.y_min < *spec.y_max)) {
    throw std::invalid_argument("chart \"" + spec.title + "\": y_min = " + describe(*spec.y_min) +
                                ", y_max = " + describe(*spec.y_max) + "; expected y_min < y_max");
  }
}

AxisRange chart_x_range(const ChartSpec& spec) {
  bool any = false;
  AxisRange r = data_range(spec, false, &any);
  if (!any) return AxisRange{};
  if (too_narrow(r)) {
    const double pad = flat_pad(0.5 * (r.min + r.max));
    r = {r.min - pad, r.max + pad};
  }
  return r;
}

AxisRange chart_y_range(const ChartSpec& spec) {
  bool any = false;
  const AxisRange data = data_range(spec, true, &any);
  const double span = too_narrow(data) ? 0.0 : data.max - data.min;
  const double margin = span > 0.0 ? 0.05 * span : flat_pad(0.5 * (data.min + data.max));
  AxisRange r{spec.y_min.value_or(any ? data.min - margin : 0.0),
              spec.y_max.value_or(any ? data.max + margin : 1.0)};
  if (!(r.max > r.min)) {
    // One limit given and all data beyond it: keep the given limit.
    const double width = span > 0.0 ? span : 1.0;
    if (spec.y_min) {
      r.max = r.min + width;
    } else {
      r.min = r.max - width;
    }
  }
  return r;
}

QColor series_colour(int index) {
  static constexpr std::array<QRgb, 8> kOkabeIto = {0x0072B2, 0xD55E00, 0x009E73, 0xCC79A7,
                                                    0xE69F00, 0x56B4E9, 0x000000, 0xF0E442};
  const auto n = static_cast<int>(kOkabeIto.size());
  return QColor(kOkabeIto[static_cast<std::size_t>(((index % n) + n) % n)]);
}

void update_chart(QChart* chart, const ChartSpec& spec, bool update_ranges) {
  validate_chart_spec(spec);
  const QList<QAbstractSeries*> all = chart->series();
  if (static_cast<std::size_t>(all.size()) != spec.series.size()) {
    throw std::invalid_argument("update_chart \"" + spec.title + "\": the chart has " +
                                std::to_string(all.size()) + " series but the spec " +
                                std::to_string(spec.series.size()) +
                                "; expected the spec the chart was built from");
  }
  for (std::size_t i = 0; i < spec.series.size(); ++i) {
    auto* series = qobject_cast<QXYSeries*>(all[static_cast<qsizetype>(i)]);
    if (!series) {
      throw std::invalid_argument("update_chart \"" + spec.title + "\": " + series_label(spec, i) +
                                  " is not an XY series of build_chart");
    }
    set_points(series, spec.series[i]);
  }
  chart->setTitle(QString::fromStdString(spec.title));
  if (!update_ranges) return;
  const QList<QAbstractAxis*> x_axes = chart->axes(Qt::Horizontal);
  const QList<QAbstractAxis*> y_axes = chart->axes(Qt::Vertical);
  if (auto* x = x_axes.isEmpty() ? nullptr : qobject_cast<QValueAxis*>(x_axes.front()))
    set_axis_range(x, chart_x_range(spec));
  if (auto* y = y_axes.isEmpty() ? nullptr : qobject_cast<QValueAxis*>(y_axes.front()))
    set_axis_range(y, chart_y_range(spec));
}

QChart* build_chart(const ChartSpec& spec, QObject* parent) {
  validate_chart_spec(spec);
  auto* chart = new QChart;
  if (parent) chart->QObject::setParent(parent);
  chart->setTheme(QChart::ChartThemeLight);  // before our colours: a theme resets them
  chart->setBackgroundBrush(Qt::white);
  chart->setBackgroundPen(Qt::NoPen);
  chart->setBackgroundRoundness(0.0);
  chart->setTitle(QString::fromStdString(spec.title));
  chart->setTitleFont(font_pt(16, true));
  chart->legend()->setAlignment(Qt::AlignBottom);
  chart->legend()->setFont(font_pt(11));

  QValueAxis* axis_x = make_axis(spec.x_label, chart_x_range(spec));
  QValueAxis* axis_y = make_axis(spec.y_label, chart_y_range(spec));
  chart->addAxis(axis_x, Qt::AlignBottom);
  chart->addAxis(axis_y, Qt::AlignLeft);
  for (std::size_t i = 0; i < spec.series.size(); ++i) {
    QXYSeries* series = make_series(spec.series[i], series_colour(static_cast<int>(i)));
    chart->addSeries(series);
    series->attachAxis(axis_x);
    series->attachAxis(axis_y);
  }
  return chart;
}

}  // namespace ropegrip::studio::charts
