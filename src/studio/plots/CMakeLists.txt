# ropegrip_studio_plots: a session's figures as ChartSpecs, and its PNG export
# through the charts component (the same code as `ropegrip experiment --out`).
ropegrip_component(ropegrip_studio_plots
  SOURCES session_charts.cpp
  DEPS ropegrip_studio_model ropegrip_studio_charts)
