// SVG drawing of the finger (left) and its sensing map (right).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "commands.hpp"

namespace ropegrip::cli {
namespace {

struct Frame {
  double x0, y0, scale, left, top;  // world (x0, y0) maps to pixel (left, top + ...)
  double height_px;
  double px(double x) const { return left + (x - x0) * scale; }
  double py(double y) const { return top + height_px - (y - y0) * scale; }
};

std::string num(double v) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(2);
  o << v;
  return o.str();
}

}  // namespace

void write_finger_svg(const std::string& path, const model::FingerModel& m,
                      const model::SensingMap& map) {
  const model::FingerGeometry& g = m.geometry;
  double xmin = 0.0, xmax = 0.0, ymin = 0.0, ymax = 0.0;
  for (const auto& p : g.nodes_mm) {
    xmin = std::min(xmin, p.x()), xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y()), ymax = std::max(ymax, p.y());
  }
  for (const auto& w : g.rope) {
    const auto p = g.waypoint_position_mm(w);
    xmin = std::min(xmin, p.x()), xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y()), ymax = std::max(ymax, p.y());
  }
  const double margin = 8.0;
  const double plot_h = 460.0;
  const double scale = plot_h / (ymax - ymin + 2 * margin);
  const double finger_w = (xmax - xmin + 2 * margin) * scale;
  const Frame f{xmin - margin, ymin - margin, scale, 20.0, 40.0, plot_h};
  const double chart_left = f.left + finger_w + 70.0;
  const double chart_w = 420.0;
  const double width = chart_left + chart_w + 30.0;
  const double height = plot_h + 100.0;

  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << num(width) << "' height='"
    << num(height) << "' font-family='sans-serif' font-size='11'>\n"
    << "<rect width='100%' height='100%' fill='white'/>\n"
    << "<text x='20' y='22' font-size='14'>Finger " << g.crossbeams << " crossbeams, "
    << g.node_count << " nodes (" << m.config.source << ")</text>\n";
  // Base plate.
  s << "<line x1='" << num(f.px(xmin - 4)) << "' y1='" << num(f.py(0)) << "' x2='"
    << num(f.px(xmax + 4)) << "' y2='" << num(f.py(0))
    << "' stroke='#999' stroke-width='2' stroke-dasharray='6,3'/>\n";
  for (const auto& seg : g.segments) {
    const auto& a = g.nodes_mm[static_cast<size_t>(seg.node_a - 1)];
    const auto& b = g.nodes_mm[static_cast<size_t>(seg.node_b - 1)];
    const char* colour = seg.kind == model::SegmentKind::kContactFlank ? "#1f5fa8"
                         : seg.kind == model::SegmentKind::kBackFlank  ? "#444"
                                                                       : "#888";
    s << "<line x1='" << num(f.px(a.x())) << "' y1='" << num(f.py(a.y())) << "' x2='"
      << num(f.px(b.x())) << "' y2='" << num(f.py(b.y())) << "' stroke='" << colour
      << "' stroke-width='" << num(std::max(1.0, seg.thickness_mm * scale))
      << "' stroke-linecap='round' opacity='0.85'/>\n";
  }
  s << "<polyline fill='none' stroke='#d62728' stroke-width='1.2' points='";
  for (const auto& w : g.rope) {
    const auto p = g.waypoint_position_mm(w);
    s << num(f.px(p.x())) << "," << num(f.py(p.y())) << " ";
  }
  s << "'/>\n";
  for (const auto& w : g.rope) {
    const auto p = g.waypoint_position_mm(w);
    s << "<circle cx='" << num(f.px(p.x())) << "' cy='" << num(f.py(p.y()))
      << "' r='2' fill='#d62728'/>\n";
  }
  for (int id = 1; id <= g.node_count; ++id) {
    const auto& p = g.nodes_mm[static_cast<size_t>(id - 1)];
    const bool back = id < g.tip_node;
    s << "<circle cx='" << num(f.px(p.x())) << "' cy='" << num(f.py(p.y()))
      << "' r='3' fill='black'/>\n"
      << "<text x='" << num(f.px(p.x()) + (back ? -22 : 7)) << "' y='" << num(f.py(p.y()) - 4)
      << "'>" << id << "</text>\n";
  }

  // Sensing map: counts per newton along s.
  double cmin = 0.0, cmax = 0.0;
  for (const auto& p : map.along_s) {
    cmin = std::min(cmin, p.counts_per_n), cmax = std::max(cmax, p.counts_per_n);
  }
  if (cmax - cmin < 1e-9) cmax = cmin + 1.0;
  const double pad = 0.08 * (cmax - cmin);
  cmin -= pad, cmax += pad;
  const double len = g.contact_flank_length_mm;
  auto cx = [&](double sv) { return chart_left + sv / len * chart_w; };
  auto cy = [&](double c) { return f.top + plot_h - (c - cmin) / (cmax - cmin) * plot_h; };
  s << "<text x='" << num(chart_left) << "' y='22' font-size='14'>Rope sensitivity along the "
    << "contact flank (counts per N)</text>\n";
  for (const auto& b : map.blind_spots) {
    s << "<rect x='" << num(cx(b.s_begin_mm)) << "' y='" << num(f.top) << "' width='"
      << num(std::max(1.0, cx(b.s_end_mm) - cx(b.s_begin_mm))) << "' height='" << num(plot_h)
      << "' fill='#f4c7c3' opacity='0.6'/>\n";
  }
  s << "<rect x='" << num(chart_left) << "' y='" << num(f.top) << "' width='" << num(chart_w)
    << "' height='" << num(plot_h) << "' fill='none' stroke='black'/>\n";
  s << "<line x1='" << num(chart_left) << "' y1='" << num(cy(0)) << "' x2='"
    << num(chart_left + chart_w) << "' y2='" << num(cy(0)) << "' stroke='#999'/>\n";
  for (int k = 0; k <= 4; ++k) {
    const double c = cmin + (cmax - cmin) * k / 4.0;
    s << "<text x='" << num(chart_left - 6) << "' y='" << num(cy(c) + 4) << "' text-anchor='end'>"
      << num(c) << "</text>\n";
  }
  for (size_t k = 0; k < map.contact_node_ids.size(); ++k) {
    const double sv = map.at_contact_nodes[k].s_mm;
    s << "<line x1='" << num(cx(sv)) << "' y1='" << num(f.top) << "' x2='" << num(cx(sv))
      << "' y2='" << num(f.top + plot_h) << "' stroke='#ccc' stroke-dasharray='3,3'/>\n"
      << "<text x='" << num(cx(sv)) << "' y='" << num(f.top + plot_h + 14)
      << "' text-anchor='middle'>" << map.contact_node_ids[k] << "</text>\n";
  }
  s << "<text x='" << num(chart_left + chart_w / 2) << "' y='" << num(f.top + plot_h + 32)
    << "' text-anchor='middle'>contact node / s from the tip (0 … " << num(len) << " mm)</text>\n";
  s << "<polyline fill='none' stroke='#1f5fa8' stroke-width='2' points='";
  for (const auto& p : map.along_s) s << num(cx(p.s_mm)) << "," << num(cy(p.counts_per_n)) << " ";
  s << "'/>\n";
  s << "<text x='" << num(chart_left) << "' y='" << num(height - 12)
    << "'>shaded: |counts per N| below " << num(map.blind_spot_threshold_counts_per_n)
    << " (blind spot)</text>\n";
  s << "</svg>\n";

  write_output_file("--svg", path, s.str());
}

}  // namespace ropegrip::cli
