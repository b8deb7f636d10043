// Headless chart rendering: the PNG's size and content, the builder's series
// and axes, the axis ranges, and the errors for every kind of bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <QtCharts/QChart>
#include <QtCharts/QLineSeries>
#include <QtCharts/QScatterSeries>
#include <QtCharts/QValueAxis>
#include <QtCore/QString>
#include <QtGui/QImage>
#include <QtWidgets/QApplication>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "ropegrip/studio/charts/chart_builder.hpp"
#include "ropegrip/studio/charts/chart_spec.hpp"

namespace ropegrip::studio::charts {
namespace {

std::string temp_png(const std::string& name) {
  // The pid keeps parallel runs from two build trees apart.
  return testing::TempDir() + "ropegrip_" + name + "_" + std::to_string(::getpid()) + ".png";
}

// Force vs time of one finger: a rising, settling step (paper Fig. 7 shape).
ChartSpec finger_chart(const std::string& title) {
  ChartSpec spec;
  spec.title = title;
  spec.x_label = "time (s)";
  spec.y_label = "normal force (N)";
  ChartSeries estimated{"estimated", {}, {}, ChartSeries::Style::kLine};
  ChartSeries actual{"actual", {}, {}, ChartSeries::Style::kDashed};
  for (int i = 0; i <= 200; ++i) {
    const double t_s = 0.05 * i;
    estimated.x.push_back(t_s);
    estimated.y.push_back(8.0 * (1.0 - std::exp(-t_s)) + 0.3 * std::sin(3.0 * t_s));
    actual.x.push_back(t_s);
    actual.y.push_back(8.0 * (1.0 - std::exp(-t_s)));
  }
  spec.series = {estimated, actual};
  return spec;
}

int distinct_colours(const QImage& image, QRect area) {
  std::set<QRgb> colours;
  for (int y = area.top(); y <= area.bottom(); ++y) {
    for (int x = area.left(); x <= area.right(); ++x) colours.insert(image.pixel(x, y) & 0xffffff);
  }
  return static_cast<int>(colours.size());
}

// Pixels within a small distance of `colour` (antialiased lines blend at their edges).
int pixels_near(const QImage& image, QRect area, QColor colour) {
  int count = 0;
  for (int y = area.top(); y <= area.bottom(); ++y) {
    for (int x = area.left(); x <= area.right(); ++x) {
      const QColor c = image.pixelColor(x, y);
      const int d = std::abs(c.red() - colour.red()) + std::abs(c.green() - colour.green()) +
                    std::abs(c.blue() - colour.blue());
      count += d <= 30 ? 1 : 0;
    }
  }
  return count;
}

// Roughly the plot area of a chart drawn in `cell`: below the title, above the
// legend (whose markers also carry the series colours) and right of the y labels.
QRect plot_area(QRect cell) {
  return QRect(cell.left() + cell.width() * 15 / 100, cell.top() + cell.height() * 15 / 100,
               cell.width() * 80 / 100, cell.height() * 60 / 100);
}

template <typename Error>
std::string message_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no exception";
  return "";
}

void expect_contains(const std::string& message, const std::string& part) {
  EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
}

TEST(ChartPng, RendersTwoSeriesAtTheRequestedSize) {
  ChartSpec spec = finger_chart("Finger 1: force vs time");
  const std::string path = temp_png("two_series");
  render_chart_png(spec, path, 1000, 600);

  QImage image;
  ASSERT_TRUE(image.load(QString::fromStdString(path), "PNG")) << path;
  std::remove(path.c_str());
  EXPECT_EQ(image.width(), 1000);
  EXPECT_EQ(image.height(), 600);
  const QRect whole = image.rect();
  EXPECT_GT(distinct_colours(image, whole), 100);  // text, grid, antialiased lines
  EXPECT_EQ(image.pixelColor(2, 2), QColor(Qt::white));
  EXPECT_GT(pixels_near(image, plot_area(whole), series_colour(0)), 300);
  EXPECT_GT(pixels_near(image, plot_area(whole), series_colour(1)), 150);  // dashed: fewer
}

TEST(ChartPng, DrawsPointSeriesAndFixedLimits) {
  ChartSpec spec;
  spec.title = "Relative error";
  spec.x_label = "time (s)";
  spec.y_label = "relative error (%)";
  ChartSeries error{"finger 1", {}, {}, ChartSeries::Style::kPoints};
  for (int i = 0; i < 40; ++i) {
    error.x.push_back(0.25 * i);
    error.y.push_back(5.0 * std::sin(0.3 * i));
  }
  spec.series = {error};
  spec.y_min = -10.0;
  spec.y_max = 10.0;
  const std::string path = temp_png("points");
  render_chart_png(spec, path);

  QImage image;
  ASSERT_TRUE(image.load(QString::fromStdString(path), "PNG")) << path;
  std::remove(path.c_str());
  EXPECT_EQ(image.size(), QSize(1200, 700));
  EXPECT_GT(pixels_near(image, plot_area(image.rect()), series_colour(0)), 40 * 20);
}

TEST(ChartGridPng, PutsThreeFingersSideBySide) {
  const std::vector<ChartSpec> fingers = {finger_chart("Finger 1"), finger_chart("Finger 2"),
                                          finger_chart("Finger 3")};
  const std::string path = temp_png("grid");
  render_chart_grid_png(fingers, 3, path, 1800, 600);

  QImage image;
  ASSERT_TRUE(image.load(QString::fromStdString(path), "PNG")) << path;
  std::remove(path.c_str());
  EXPECT_EQ(image.size(), QSize(1800, 600));
  for (int col = 0; col < 3; ++col) {
    const QRect cell(col * 600, 0, 600, 600);
    SCOPED_TRACE("cell " + std::to_string(col));
    EXPECT_GT(distinct_colours(image, cell), 50);
    EXPECT_GT(pixels_near(image, plot_area(cell), series_colour(0)), 200);
    EXPECT_GT(pixels_near(image, plot_area(cell), series_colour(1)), 100);
  }
}

TEST(ChartPng, RejectsBadInputNamingTheField) {
  const std::string path = temp_png("never_written");
  const auto render = [&](const ChartSpec& spec) { render_chart_png(spec, path); };
  using Invalid = std::invalid_argument;

  ChartSpec empty = finger_chart("empty");
  empty.series.clear();
  expect_contains(message_of<Invalid>([&] { render(empty); }), "series is empty");

  ChartSpec mismatch = finger_chart("mismatch");
  mismatch.series[1].y.pop_back();
  const std::string m = message_of<Invalid>([&] { render(mismatch); });
  expect_contains(m, "series[1] \"actual\"");
  expect_contains(m, "x has 201 values but y has 200");

  ChartSpec nan_y = finger_chart("nan");
  nan_y.series[0].y[7] = std::numeric_limits<double>::quiet_NaN();
  const std::string n = message_of<Invalid>([&] { render(nan_y); });
  expect_contains(n, "series[0] \"estimated\": y[7] = nan");
  expect_contains(n, "expected a finite value");

  ChartSpec inf_x = finger_chart("inf");
  inf_x.series[1].x[0] = std::numeric_limits<double>::infinity();
  expect_contains(message_of<Invalid>([&] { render(inf_x); }), "series[1] \"actual\": x[0] = inf");

  ChartSpec bad_limit = finger_chart("limit");
  bad_limit.y_max = std::numeric_limits<double>::quiet_NaN();
  expect_contains(message_of<Invalid>([&] { render(bad_limit); }), "y_max = nan");

  ChartSpec crossed = finger_chart("crossed");
  crossed.y_min = 5.0;
  crossed.y_max = 1.0;
  expect_contains(message_of<Invalid>([&] { render(crossed); }),
                  "y_min = 5, y_max = 1; expected y_min < y_max");

  const ChartSpec good = finger_chart("good");
  const std::string w = message_of<Invalid>([&] { render_chart_png(good, path, 50, 700); });
  expect_contains(w, "width_px = 50; expected 100..8000");
  expect_contains(message_of<Invalid>([&] { render_chart_png(good, path, 1200, 9000); }),
                  "height_px = 9000; expected 100..8000");

  expect_contains(message_of<Invalid>([&] { render_chart_grid_png({}, 3, path, 1800, 600); }),
                  "charts is empty");
  expect_contains(message_of<Invalid>([&] { render_chart_grid_png({good}, 0, path, 1800, 600); }),
                  "columns = 0; expected at least 1");
  expect_contains(message_of<Invalid>([&] {
                    render_chart_grid_png({good, nan_y}, 2, path, 1800, 600);
                  }),
                  "charts[1]: series[0] \"estimated\": y[7] = nan");
  EXPECT_NE(access(path.c_str(), F_OK), 0) << "nothing is written for bad input";
}

TEST(ChartPng, UnwritablePathThrowsRuntimeErrorNamingIt) {
  const std::string path = "/nonexistent-dir/x.png";
  expect_contains(
      message_of<std::runtime_error>([&] { render_chart_png(finger_chart("unwritable"), path); }),
      "'" + path + "'");
  expect_contains(message_of<std::runtime_error>([&] {
                    render_chart_grid_png({finger_chart("unwritable")}, 1, path, 600, 400);
                  }),
                  "'" + path + "'");
}

TEST(ChartRanges, XFollowsTheDataAndYAddsFivePercent) {
  const ChartSpec spec = finger_chart("ranges");
  const AxisRange x = chart_x_range(spec);
  EXPECT_DOUBLE_EQ(x.min, 0.0);
  EXPECT_DOUBLE_EQ(x.max, 10.0);

  ChartSpec simple;
  simple.series = {{"a", {0.0, 1.0}, {2.0, 4.0}}, {"b", {3.0}, {-2.0}}};
  EXPECT_DOUBLE_EQ(chart_x_range(simple).max, 3.0);
  const AxisRange y = chart_y_range(simple);
  EXPECT_DOUBLE_EQ(y.min, -2.0 - 0.3);
  EXPECT_DOUBLE_EQ(y.max, 4.0 + 0.3);

  simple.y_min = 0.0;
  EXPECT_DOUBLE_EQ(chart_y_range(simple).min, 0.0);
  EXPECT_DOUBLE_EQ(chart_y_range(simple).max, 4.3);
  simple.y_max = 5.0;
  EXPECT_DOUBLE_EQ(chart_y_range(simple).max, 5.0);
}

TEST(ChartRanges, FlatOrMissingDataStillGivesAnAxis) {
  ChartSpec one;
  one.series = {{"one point", {2.0}, {10.0}}};
  EXPECT_LT(chart_x_range(one).min, 2.0);
  EXPECT_GT(chart_x_range(one).max, 2.0);
  EXPECT_DOUBLE_EQ(chart_y_range(one).min, 9.5);
  EXPECT_DOUBLE_EQ(chart_y_range(one).max, 10.5);

  ChartSpec live;  // a studio view before the first sample
  live.series = {{"finger 1", {}, {}}};
  EXPECT_NO_THROW(validate_chart_spec(live));
  EXPECT_LT(chart_x_range(live).min, chart_x_range(live).max);
  EXPECT_LT(chart_y_range(live).min, chart_y_range(live).max);

  one.y_min = 20.0;  // all data below the fixed lower limit
  EXPECT_LT(chart_y_range(one).min, chart_y_range(one).max);
}

TEST(ChartBuilder, MakesOneSeriesPerSpecOnValueAxes) {
  if (!QCoreApplication::instance()) {
    static int argc = 1;
    static char arg0[] = "chart_png_test";
    static char* argv[] = {arg0, nullptr};
    static QApplication* app = new QApplication(argc, argv);
    (void)app;
  }
  ChartSpec spec = finger_chart("builder");
  spec.series.push_back({"samples", {1.0, 2.0}, {3.0, 4.0}, ChartSeries::Style::kPoints});
  const std::unique_ptr<QChart> chart(build_chart(spec));
  const QList<QAbstractSeries*> series = chart->series();
  ASSERT_EQ(series.size(), 3);
  auto* estimated = qobject_cast<QLineSeries*>(series[0]);
  auto* actual = qobject_cast<QLineSeries*>(series[1]);
  auto* samples = qobject_cast<QScatterSeries*>(series[2]);
  ASSERT_TRUE(estimated && actual && samples);
  EXPECT_EQ(estimated->name(), QString("estimated"));
  EXPECT_EQ(estimated->count(), 201);
  EXPECT_EQ(estimated->pen().style(), Qt::SolidLine);
  EXPECT_EQ(actual->pen().style(), Qt::DashLine);
  EXPECT_EQ(estimated->color(), series_colour(0));
  EXPECT_EQ(samples->color(), series_colour(2));
  EXPECT_NE(series_colour(0), series_colour(1));

  const QList<QAbstractAxis*> x_axes = chart->axes(Qt::Horizontal);
  const QList<QAbstractAxis*> y_axes = chart->axes(Qt::Vertical);
  ASSERT_EQ(x_axes.size(), 1);
  ASSERT_EQ(y_axes.size(), 1);
  auto* axis_x = qobject_cast<QValueAxis*>(x_axes[0]);
  auto* axis_y = qobject_cast<QValueAxis*>(y_axes[0]);
  ASSERT_TRUE(axis_x && axis_y);
  EXPECT_DOUBLE_EQ(axis_x->min(), chart_x_range(spec).min);
  EXPECT_DOUBLE_EQ(axis_x->max(), chart_x_range(spec).max);
  EXPECT_DOUBLE_EQ(axis_y->min(), chart_y_range(spec).min);
  EXPECT_DOUBLE_EQ(axis_y->max(), chart_y_range(spec).max);
  EXPECT_EQ(axis_x->titleText(), QString("time (s)"));
  EXPECT_EQ(chart->backgroundBrush().color(), QColor(Qt::white));
}

}  // namespace
}  // namespace ropegrip::studio::charts
