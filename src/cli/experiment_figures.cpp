// The paper's Figs. 7–9 for every case of `ropegrip experiment --out DIR`,
// drawn with the studio's chart code (src/studio/charts).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "commands.hpp"
#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/studio/charts/chart_spec.hpp"

namespace ropegrip::cli {
namespace {

using studio::charts::ChartSeries;
using studio::charts::ChartSpec;

ChartSeries series(const char* name, ChartSeries::Style style) {
  ChartSeries s;
  s.name = name;
  s.style = style;
  return s;
}

}  // namespace

void write_experiment_figures(const std::filesystem::path& dir,
                              const experiment::ExperimentResult& result) {
  for (const experiment::CaseResult& c : result.cases) {
    char stem[64];
    std::snprintf(stem, sizeof stem, "d%g_n%d", std::round(10.0 * c.diameter_mm) / 10.0, c.node);
    char title[96];
    std::snprintf(title, sizeof title, "D = %.0f mm, first contact at node %d", c.diameter_mm,
                  c.node);
    // From first contact on: the free approach is flat zero.
    size_t first = 0;
    while (first < c.run.samples.size() && !c.estimates[first][0].contact &&
           !c.estimates[first][1].contact && !c.estimates[first][2].contact)
      ++first;
    first = first > 50 ? first - 50 : 0;

    // Fig. 7: each finger's force.
    std::vector<ChartSpec> fingers;
    for (size_t i = 0; i < twin::kFingerCount; ++i) {
      ChartSpec spec;
      spec.title = "finger " + std::to_string(i + 1) + ", " + title;
      spec.x_label = "time (s)";
      spec.y_label = "contact force (N)";
      ChartSeries truth = series("actual (reference sensor)", ChartSeries::Style::kLine);
      ChartSeries model = series("model method", ChartSeries::Style::kLine);
      ChartSeries paper = series("paper method", ChartSeries::Style::kDashed);
      for (size_t k = first; k < c.run.samples.size(); ++k) {
        const double t = c.run.samples[k].time_s;
        const experiment::EstimateSample& e = c.estimates[k][i];
        truth.x.push_back(t);
        truth.y.push_back(c.run.samples[k].fingers[i].reference_force_n);
        model.x.push_back(t);
        model.y.push_back(e.contact ? e.model.force_n : 0.0);
        paper.x.push_back(t);
        paper.y.push_back(e.contact ? e.paper.force_n : 0.0);
      }
      spec.series = {truth, model, paper};
      fingers.push_back(spec);
    }
    studio::charts::render_chart_grid_png(
        fingers, 3, (dir / ("fig7_fingers_" + std::string(stem) + ".png")).string(), 2400, 700);

    // Fig. 8: the three fingers' average, estimated against actual; Fig. 9:
    // its relative error where the actual force is above 5 % of its peak.
    ChartSpec average;
    average.title = std::string("average of three fingers, ") + title;
    average.x_label = "time (s)";
    average.y_label = "contact force (N)";
    ChartSpec error;
    error.title = std::string("relative error of the average force, ") + title;
    error.x_label = "time (s)";
    error.y_label = "relative error (%)";
    ChartSeries truth = series("actual (reference sensor)", ChartSeries::Style::kLine);
    ChartSeries model = series("model method", ChartSeries::Style::kLine);
    ChartSeries paper = series("paper method", ChartSeries::Style::kDashed);
    ChartSeries model_error = series("model method", ChartSeries::Style::kLine);
    ChartSeries paper_error = series("paper method", ChartSeries::Style::kDashed);
    const double peak = experiment::mean_true_force_peak_n(c.run);
    for (size_t k = first; k < c.run.samples.size(); ++k) {
      const twin::TwinSample& s = c.run.samples[k];
      double actual = 0.0, true_mean = 0.0, m = 0.0, p = 0.0;
      for (size_t i = 0; i < twin::kFingerCount; ++i) {
        const experiment::EstimateSample& e = c.estimates[k][i];
        actual += s.fingers[i].reference_force_n / twin::kFingerCount;
        true_mean += s.fingers[i].true_force_n / twin::kFingerCount;
        m += (e.contact ? e.model.force_n : 0.0) / twin::kFingerCount;
        p += (e.contact ? e.paper.force_n : 0.0) / twin::kFingerCount;
      }
      truth.x.push_back(s.time_s);
      truth.y.push_back(actual);
      model.x.push_back(s.time_s);
      model.y.push_back(m);
      paper.x.push_back(s.time_s);
      paper.y.push_back(p);
      if (true_mean > 0.05 * peak) {
        model_error.x.push_back(s.time_s);
        model_error.y.push_back(100.0 * (m - true_mean) / true_mean);
        paper_error.x.push_back(s.time_s);
        paper_error.y.push_back(100.0 * (p - true_mean) / true_mean);
      }
    }
    average.series = {truth, model, paper};
    studio::charts::render_chart_png(
        average, (dir / ("fig8_average_" + std::string(stem) + ".png")).string());
    error.series = {model_error, paper_error};
    studio::charts::render_chart_png(error,
                                     (dir / ("fig9_error_" + std::string(stem) + ".png")).string());
  }
}

}  // namespace ropegrip::cli
