# ropegrip_studio_charts: line charts from Qt-free ChartSpecs (chart_spec.hpp),
# built as QCharts for the studio and rendered headless to PNG for the CLI.
# Host only. Qt's imported targets bring their headers in as SYSTEM includes,
# so -Werror applies to our code only. No Q_OBJECT classes here: no AUTOMOC.
find_package(Qt6 6.2 COMPONENTS Widgets Charts REQUIRED)

ropegrip_component(ropegrip_studio_charts
  SOURCES chart_builder.cpp render_png.cpp
  DEPS Qt6::Widgets Qt6::Charts)
