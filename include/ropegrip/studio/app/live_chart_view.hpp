// One live figure of the studio: a QChartView holding a chart made by the
// charts component from a ChartSpec, updated in place, with zoom (drag a
// rectangle, mouse wheel; right click zooms out, double click resets) and a
// cursor that reports the data coordinates under the mouse.
#pragma once

#include <QtCharts/QChartView>
#include <QtCore/QPointF>

#include "ropegrip/studio/charts/chart_spec.hpp"

namespace ropegrip::studio::app {

class LiveChartView : public QChartView {
  Q_OBJECT

 public:
  explicit LiveChartView(const charts::ChartSpec& initial, QWidget* parent = nullptr);

  // New data; the axes follow it unless the user has zoomed.
  void update_spec(const charts::ChartSpec& spec);
  bool zoomed() const { return zoomed_; }
  void reset_zoom();
  // The x range shown (the data's when not zoomed).
  std::pair<double, double> x_range() const;

 signals:
  void hovered(QPointF value);  // chart coordinates under the mouse
  void zoomChanged(bool zoomed);

 protected:
  void mouseMoveEvent(QMouseEvent* event) override;
  void mouseReleaseEvent(QMouseEvent* event) override;
  void mouseDoubleClickEvent(QMouseEvent* event) override;
  void wheelEvent(QWheelEvent* event) override;

 private:
  void set_zoomed(bool zoomed);
  bool zoomed_ = false;
};

}  // namespace ropegrip::studio::app
