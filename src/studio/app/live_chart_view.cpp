#include "ropegrip/studio/app/live_chart_view.hpp"

#include <QtCharts/QValueAxis>
#include <QtGui/QMouseEvent>
#include <QtGui/QWheelEvent>

#include "ropegrip/studio/charts/chart_builder.hpp"

namespace ropegrip::studio::app {

LiveChartView::LiveChartView(const charts::ChartSpec& initial, QWidget* parent)
    : QChartView(charts::build_chart(initial), parent) {
  // Live views redraw many times a second: no antialiasing (the PNG export has it).
  setRenderHint(QPainter::Antialiasing, false);
  setRubberBand(QChartView::RectangleRubberBand);
  setMouseTracking(true);
  setMinimumSize(320, 220);
  chart()->legend()->setFont(QFont(font().family(), 8));
  chart()->setMargins(QMargins(4, 4, 4, 4));
}

void LiveChartView::update_spec(const charts::ChartSpec& spec) {
  charts::update_chart(chart(), spec, !zoomed_);
}

void LiveChartView::reset_zoom() {
  chart()->zoomReset();
  set_zoomed(false);
}

std::pair<double, double> LiveChartView::x_range() const {
  const QList<QAbstractAxis*> axes = chart()->axes(Qt::Horizontal);
  if (auto* x = axes.isEmpty() ? nullptr : qobject_cast<QValueAxis*>(axes.front()))
    return {x->min(), x->max()};
  return {0.0, 1.0};
}

void LiveChartView::set_zoomed(bool zoomed) {
  if (zoomed == zoomed_) return;
  zoomed_ = zoomed;
  emit zoomChanged(zoomed);
}

void LiveChartView::mouseMoveEvent(QMouseEvent* event) {
  emit hovered(chart()->mapToValue(event->position()));
  QChartView::mouseMoveEvent(event);
}

void LiveChartView::mouseReleaseEvent(QMouseEvent* event) {
  QChartView::mouseReleaseEvent(event);  // the rubber band zooms in (left) or out (right)
  if (event->button() == Qt::LeftButton || event->button() == Qt::RightButton) set_zoomed(true);
}

void LiveChartView::mouseDoubleClickEvent(QMouseEvent* event) {
  reset_zoom();
  event->accept();
}

void LiveChartView::wheelEvent(QWheelEvent* event) {
  const double steps = event->angleDelta().y() / 120.0;
  if (steps == 0.0) return;
  chart()->zoom(steps > 0 ? 1.25 : 0.8);
  set_zoomed(true);
  event->accept();
}

}  // namespace ropegrip::studio::app
