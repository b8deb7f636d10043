#include "ropegrip/studio/plots/session_charts.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

namespace ropegrip::studio::plots {
namespace {

using charts::ChartSeries;
using charts::ChartSpec;
using model::Sample;
using model::SessionModel;

using Value = std::function<double(const Sample&)>;  // NaN: no point

// The samples inside the range: [first, last).
std::pair<std::size_t, std::size_t> window(const SessionModel& m, const PlotRange& r) {
  const auto& s = m.samples();
  auto lo = s.begin();
  auto hi = s.end();
  if (r.from_s)
    lo = std::lower_bound(s.begin(), s.end(), *r.from_s,
                          [](const Sample& a, double t) { return a.t_s < t; });
  if (r.to_s)
    hi =
        std::upper_bound(lo, s.end(), *r.to_s, [](double t, const Sample& a) { return t < a.t_s; });
  return {static_cast<std::size_t>(lo - s.begin()), static_cast<std::size_t>(hi - s.begin())};
}

ChartSeries make_series(const SessionModel& m, const PlotRange& r, std::string name,
                        ChartSeries::Style style, const Value& value) {
  ChartSeries out;
  out.name = std::move(name);
  out.style = style;
  const auto& s = m.samples();
  const auto [first, last] = window(m, r);
  const std::size_t n = last - first;
  const std::size_t max_points = std::max<std::size_t>(r.max_points, 4);
  auto add = [&](std::size_t k) {
    const double v = value(s[k]);
    if (!std::isfinite(v)) return;
    out.x.push_back(s[k].t_s);
    out.y.push_back(v);
  };
  if (n <= max_points) {
    out.x.reserve(n);
    out.y.reserve(n);
    for (std::size_t k = first; k < last; ++k) add(k);
    return out;
  }
  // Min and max of each bucket, in time order.
  const std::size_t buckets = max_points / 2;
  out.x.reserve(2 * buckets);
  out.y.reserve(2 * buckets);
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t lo = first + n * b / buckets, hi = first + n * (b + 1) / buckets;
    std::size_t at_min = hi, at_max = hi;
    for (std::size_t k = lo; k < hi; ++k) {
      const double v = value(s[k]);
      if (!std::isfinite(v)) continue;
      if (at_min == hi || v < value(s[at_min])) at_min = k;
      if (at_max == hi || v > value(s[at_max])) at_max = k;
    }
    if (at_min == hi) continue;
    add(std::min(at_min, at_max));
    if (at_max != at_min) add(std::max(at_min, at_max));
  }
  return out;
}

ChartSpec base(std::string title, std::string y_label) {
  ChartSpec spec;
  spec.title = std::move(title);
  spec.x_label = "time (s)";
  spec.y_label = std::move(y_label);
  return spec;
}

std::string actual_name(const SessionModel& m) {
  return m.has_actual() ? "actual (reference sensor)" : "actual (no reference sensor on this link)";
}

}  // namespace

ChartSpec finger_force_chart(const SessionModel& m, int finger, const PlotRange& r) {
  const auto i = static_cast<std::size_t>(std::clamp(finger, 0, model::kFingerCount - 1));
  ChartSpec spec = base("finger " + std::to_string(i + 1) + ": contact force", "contact force (N)");
  spec.series.push_back(make_series(
      m, r, "estimated (model method)", ChartSeries::Style::kLine,
      [i](const Sample& s) { return s.fingers[i].contact ? s.fingers[i].force_n : 0.0; }));
  spec.series.push_back(make_series(
      m, r, actual_name(m), ChartSeries::Style::kDashed,
      [i](const Sample& s) { return static_cast<double>(s.fingers[i].reference_force_n); }));
  return spec;
}

ChartSpec average_chart(const SessionModel& m, const PlotRange& r) {
  ChartSpec spec = base("average of the three fingers", "contact force (N)");
  spec.series.push_back(make_series(m, r, "estimated (model method)", ChartSeries::Style::kLine,
                                    [](const Sample& s) { return s.average_n; }));
  spec.series.push_back(make_series(m, r, actual_name(m), ChartSeries::Style::kDashed,
                                    [](const Sample& s) { return s.actual_average_n; }));
  return spec;
}

ChartSpec error_chart(const SessionModel& m, const PlotRange& r) {
  ChartSpec spec = base("relative error of the average", "relative error (%)");
  spec.series.push_back(
      make_series(m, r, m.has_actual() ? "estimated vs actual" : "no actual force on this link",
                  ChartSeries::Style::kLine, [](const Sample& s) { return s.relative_error_pct; }));
  return spec;
}

ChartSpec node_chart(const SessionModel& m, const PlotRange& r) {
  ChartSpec spec = base("contact node", "node (10 … 16)");
  for (int f = 0; f < model::kFingerCount; ++f) {
    const auto i = static_cast<std::size_t>(f);
    spec.series.push_back(make_series(
        m, r, "finger " + std::to_string(f + 1), ChartSeries::Style::kLine, [i](const Sample& s) {
          return s.fingers[i].node != 0 ? static_cast<double>(s.fingers[i].node)
                                        : std::numeric_limits<double>::quiet_NaN();
        }));
  }
  spec.y_min = 9.5;
  spec.y_max = 16.5;
  return spec;
}

ChartSpec figure_chart(const SessionModel& m, Figure figure, const PlotRange& r) {
  switch (figure) {
    case Figure::kFinger1:
      return finger_force_chart(m, 0, r);
    case Figure::kFinger2:
      return finger_force_chart(m, 1, r);
    case Figure::kFinger3:
      return finger_force_chart(m, 2, r);
    case Figure::kAverage:
      return average_chart(m, r);
    case Figure::kError:
      return error_chart(m, r);
    case Figure::kNodes:
      return node_chart(m, r);
  }
  return average_chart(m, r);
}

std::vector<ChartSpec> session_charts(const SessionModel& m, const PlotRange& r) {
  std::vector<ChartSpec> out;
  for (int k = 0; k < kFigureCount; ++k) out.push_back(figure_chart(m, static_cast<Figure>(k), r));
  return out;
}

void export_session_png(const SessionModel& m, const std::string& path, const PlotRange& r,
                        int width_px, int height_px) {
  charts::render_chart_grid_png(session_charts(m, r), 3, path, width_px, height_px);
}

}  // namespace ropegrip::studio::plots
