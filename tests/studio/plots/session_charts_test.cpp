// The session's figures: their series, the thinning that keeps peaks, the
// range, a live chart updated in place (update_chart), and the PNG export
// through the charts component.
#include "ropegrip/studio/plots/session_charts.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <QtCharts/QChart>
#include <QtCharts/QValueAxis>
#include <QtCharts/QXYSeries>
#include <QtGui/QImage>
#include <QtWidgets/QApplication>
#include <algorithm>
#include <cstdio>
#include <set>

#include "../support/fake_device.hpp"
#include "../support/widgets_app.hpp"
#include "ropegrip/studio/charts/chart_builder.hpp"

namespace ropegrip::studio::plots {
namespace {

namespace p = ropegrip::protocol;
using model::SessionModel;

QApplication& app() {
  return testing::widgets_app();
}

SessionModel grasp(bool truth, int samples = 600) {
  SessionModel m;
  for (int k = 0; k < samples; ++k) {
    const p::Telemetry t = testing::synthetic_telemetry(k);
    m.add_telemetry(t);
    if (truth) m.add_plant_truth(testing::synthetic_truth(t));
  }
  return m;
}

TEST(SessionCharts, DrawEachFigureFromTheModel) {
  const SessionModel m = grasp(true);
  const std::vector<charts::ChartSpec> all = session_charts(m);
  ASSERT_EQ(all.size(), 6u);
  for (const charts::ChartSpec& c : all) EXPECT_NO_THROW(charts::validate_chart_spec(c));
  EXPECT_EQ(all[0].title, "finger 1: contact force");
  ASSERT_EQ(all[1].series.size(), 2u);
  EXPECT_EQ(all[1].series[0].y.size(), 600u);
  EXPECT_EQ(all[1].series[0].y[300], m.samples()[300].fingers[1].force_n);
  EXPECT_EQ(all[1].series[1].name, "actual (reference sensor)");
  EXPECT_EQ(all[3].series[1].y[400], m.samples()[400].actual_average_n);
  // The error is drawn only where it is scored; the nodes only in contact.
  EXPECT_LT(all[4].series[0].y.size(), 600u);
  EXPECT_GT(all[4].series[0].y.size(), 400u);
  EXPECT_EQ(all[5].series.size(), 3u);
  EXPECT_EQ(all[5].series[2].y.size(), 600u - 120u);
  EXPECT_EQ(all[5].series[2].y.front(), 14.0);
  EXPECT_EQ(all[5].y_min, 9.5);

  const SessionModel hardware = grasp(false);
  const charts::ChartSpec avg = average_chart(hardware);
  EXPECT_TRUE(avg.series[1].y.empty());
  EXPECT_EQ(avg.series[1].name, "actual (no reference sensor on this link)");
}

TEST(SessionCharts, ThinsLongSeriesKeepingThePeaksAndHonoursTheRange) {
  SessionModel m;
  for (int k = 0; k < 50000; ++k) {
    p::Telemetry t = testing::synthetic_telemetry(200);
    t.time_us = 1000u * static_cast<std::uint32_t>(k);
    t.fingers[0].force_n = k == 31234 ? 50.0f : 1.0f;  // one spike
    m.add_telemetry(t);
  }
  PlotRange r;
  r.max_points = 1000;
  const charts::ChartSpec c = finger_force_chart(m, 0, r);
  EXPECT_LE(c.series[0].x.size(), 1000u);
  EXPECT_EQ(*std::max_element(c.series[0].y.begin(), c.series[0].y.end()), 50.0);
  EXPECT_TRUE(std::is_sorted(c.series[0].x.begin(), c.series[0].x.end()));
  r.from_s = 10.0;
  r.to_s = 12.0;
  const charts::ChartSpec z = finger_force_chart(m, 0, r);
  ASSERT_FALSE(z.series[0].x.empty());
  EXPECT_GE(z.series[0].x.front(), 10.0);
  EXPECT_LE(z.series[0].x.back(), 12.0);
}

TEST(SessionCharts, UpdatesALiveChartInPlace) {
  app();
  SessionModel m = grasp(true, 150);
  QChart* chart = charts::build_chart(average_chart(m));
  for (int k = 150; k < 600; ++k) {
    const p::Telemetry t = testing::synthetic_telemetry(k);
    m.add_telemetry(t);
    m.add_plant_truth(testing::synthetic_truth(t));
  }
  charts::update_chart(chart, average_chart(m));
  auto* series = qobject_cast<QXYSeries*>(chart->series().at(0));
  ASSERT_NE(series, nullptr);
  EXPECT_EQ(series->count(), 600);
  auto* x = qobject_cast<QValueAxis*>(chart->axes(Qt::Horizontal).at(0));
  EXPECT_NEAR(x->max(), m.last_time_s(), 1e-9);
  // Zoomed: points change, the axes stay.
  x->setRange(0.1, 0.2);
  charts::update_chart(chart, average_chart(m), false);
  EXPECT_DOUBLE_EQ(x->max(), 0.2);
  EXPECT_THROW(charts::update_chart(chart, node_chart(m)), std::invalid_argument);
  delete chart;
}

TEST(SessionCharts, ExportsThePlotsAsOnePng) {
  app();
  const SessionModel m = grasp(true);
  const std::string path =
      ::testing::TempDir() + "ropegrip_session_" + std::to_string(::getpid()) + ".png";
  export_session_png(m, path, {}, 1800, 1000);
  QImage image(QString::fromStdString(path));
  ASSERT_FALSE(image.isNull());
  EXPECT_EQ(image.width(), 1800);
  std::set<QRgb> colours;
  for (int y = 0; y < image.height(); y += 3)
    for (int x = 0; x < image.width(); x += 3) colours.insert(image.pixel(x, y) & 0xffffff);
  EXPECT_GT(colours.size(), 50u);
  std::remove(path.c_str());
  EXPECT_THROW(export_session_png(m, "/nonexistent/dir/x.png"), std::runtime_error);
}

}  // namespace
}  // namespace ropegrip::studio::plots
