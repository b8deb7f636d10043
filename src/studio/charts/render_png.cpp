// Headless PNG rendering of ChartSpecs: each chart is built by build_chart,
// laid out in its own QGraphicsScene and painted into one QImage.
#include <QtCharts/QChart>
#include <QtCore/QByteArray>
#include <QtCore/QCoreApplication>
#include <QtCore/QRect>
#include <QtCore/QString>
#include <QtGui/QImage>
#include <QtGui/QImageWriter>
#include <QtGui/QPainter>
#include <QtWidgets/QApplication>
#include <QtWidgets/QGraphicsLayout>
#include <QtWidgets/QGraphicsScene>
#include <stdexcept>
#include <string>

#include "ropegrip/studio/charts/chart_builder.hpp"
#include "ropegrip/studio/charts/chart_spec.hpp"

namespace ropegrip::studio::charts {
namespace {

constexpr int kMinSidePx = 100;
constexpr int kMaxSidePx = 8000;

void check_side(const char* caller, const char* field, int value_px) {
  if (value_px < kMinSidePx || value_px > kMaxSidePx) {
    throw std::invalid_argument(std::string(caller) + ": " + field + " = " +
                                std::to_string(value_px) + "; expected " +
                                std::to_string(kMinSidePx) + ".." + std::to_string(kMaxSidePx));
  }
}

// Qt Charts draws through QGraphicsWidget, which needs a QApplication. The CLI
// has none, so the first render makes one for the life of the process; it is
// never destroyed because Qt's own globals may already be gone at exit.
void ensure_application() {
  if (QCoreApplication* existing = QCoreApplication::instance()) {
    if (!qobject_cast<QApplication*>(existing)) {
      throw std::runtime_error(
          "render_chart_png: the running QCoreApplication is not a QApplication; Qt Charts "
          "needs QApplication");
    }
    return;
  }
  // No display (CI, ssh): render offscreen instead of failing to reach X11.
  if (qEnvironmentVariableIsEmpty("DISPLAY") && qEnvironmentVariableIsEmpty("WAYLAND_DISPLAY") &&
      !qEnvironmentVariableIsSet("QT_QPA_PLATFORM")) {
    qputenv("QT_QPA_PLATFORM", QByteArray("offscreen"));
  }
  static int argc = 1;
  static char arg0[] = "ropegrip";
  static char* argv[] = {arg0, nullptr};
  static QApplication* app = new QApplication(argc, argv);
  (void)app;
}

void paint_chart(const ChartSpec& spec, QPainter& painter, const QRect& target) {
  QGraphicsScene scene;
  QChart* chart = build_chart(spec);
  scene.addItem(chart);  // the scene deletes it
  const QRectF source(0.0, 0.0, target.width(), target.height());
  chart->setGeometry(source);
  // Lay the chart out now; without an event loop it would wait for one.
  chart->layout()->activate();
  scene.render(&painter, QRectF(target), source);
}

// Paints charts[i] into cell i of a grid `columns` wide, then writes the PNG.
void render_grid(const char* caller, const ChartSpec* charts, int count, int columns,
                 const std::string& path, int width_px, int height_px) {
  ensure_application();
  const int rows = (count + columns - 1) / columns;
  QImage image(width_px, height_px, QImage::Format_RGB32);
  image.fill(Qt::white);
  {
    QPainter painter(&image);
    painter.setRenderHints(QPainter::Antialiasing | QPainter::TextAntialiasing);
    for (int i = 0; i < count; ++i) {
      const int col = i % columns, row = i / columns;
      const int x0 = col * width_px / columns, x1 = (col + 1) * width_px / columns;
      const int y0 = row * height_px / rows, y1 = (row + 1) * height_px / rows;
      paint_chart(charts[i], painter, QRect(x0, y0, x1 - x0, y1 - y0));
    }
  }
  QImageWriter writer(QString::fromStdString(path), "png");
  if (!writer.write(image)) {
    throw std::runtime_error(std::string(caller) + ": cannot write PNG '" + path +
                             "': " + writer.errorString().toStdString());
  }
}

}  // namespace

void render_chart_png(const ChartSpec& spec, const std::string& path, int width_px, int height_px) {
  constexpr const char* kCaller = "render_chart_png";
  check_side(kCaller, "width_px", width_px);
  check_side(kCaller, "height_px", height_px);
  try {
    validate_chart_spec(spec);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(kCaller) + ": " + e.what());
  }
  render_grid(kCaller, &spec, 1, 1, path, width_px, height_px);
}

void render_chart_grid_png(const std::vector<ChartSpec>& charts, int columns,
                           const std::string& path, int width_px, int height_px) {
  constexpr const char* kCaller = "render_chart_grid_png";
  check_side(kCaller, "width_px", width_px);
  check_side(kCaller, "height_px", height_px);
  if (charts.empty()) {
    throw std::invalid_argument(std::string(kCaller) +
                                ": charts is empty; expected at least one chart");
  }
  if (columns < 1) {
    throw std::invalid_argument(std::string(kCaller) + ": columns = " + std::to_string(columns) +
                                "; expected at least 1");
  }
  for (std::size_t i = 0; i < charts.size(); ++i) {
    try {
      validate_chart_spec(charts[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(kCaller) + ": charts[" + std::to_string(i) +
                                  "]: " + e.what());
    }
  }
  render_grid(kCaller, charts.data(), static_cast<int>(charts.size()), columns, path, width_px,
              height_px);
}

}  // namespace ropegrip::studio::charts
