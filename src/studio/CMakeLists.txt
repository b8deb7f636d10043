# ropegrip studio, the upper computer (DESIGN.md §6, docs/studio.md), one
# small target per layer: link (Qt Core) → model (Qt-free) → record (CSV,
# Qt-free) → plots (ChartSpecs and PNG, the charts component) → app (Widgets).
add_subdirectory(link)
add_subdirectory(model)
add_subdirectory(plots)
add_subdirectory(record)
add_subdirectory(app)
