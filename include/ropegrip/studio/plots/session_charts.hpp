// The studio's figures of a session, as the charts component's ChartSpecs
// (one plotting stack: the live views build and update QCharts from them,
// the PNG export renders them like `ropegrip experiment --out` does):
// the force of each finger (paper Fig. 7), the average of the fingers
// against the actual average (Fig. 8), its relative error (Fig. 9) and the
// contact node of each finger.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "ropegrip/studio/charts/chart_spec.hpp"
#include "ropegrip/studio/model/session_model.hpp"

namespace ropegrip::studio::plots {

struct PlotRange {
  // Session time, seconds; unset = from the oldest / to the newest sample.
  std::optional<double> from_s, to_s;
  // Points per series at most: beyond it each bucket keeps its min and max,
  // so peaks survive the thinning.
  std::size_t max_points = 2000;
};

enum class Figure { kFinger1, kFinger2, kFinger3, kAverage, kError, kNodes };
inline constexpr int kFigureCount = 6;

charts::ChartSpec finger_force_chart(const model::SessionModel& model, int finger,
                                     const PlotRange& range = {});
charts::ChartSpec average_chart(const model::SessionModel& model, const PlotRange& range = {});
charts::ChartSpec error_chart(const model::SessionModel& model, const PlotRange& range = {});
charts::ChartSpec node_chart(const model::SessionModel& model, const PlotRange& range = {});
charts::ChartSpec figure_chart(const model::SessionModel& model, Figure figure,
                               const PlotRange& range = {});
// All six, in Figure order.
std::vector<charts::ChartSpec> session_charts(const model::SessionModel& model,
                                              const PlotRange& range = {});

// The six figures in one PNG, three per row. Throws as
// charts::render_chart_grid_png does (std::runtime_error naming the path).
void export_session_png(const model::SessionModel& model, const std::string& path,
                        const PlotRange& range = {}, int width_px = 2400, int height_px = 1400);

}  // namespace ropegrip::studio::plots
