#include "ropegrip/model/gripper_config.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "ropegrip/model/angles.hpp"
#include "ropegrip/model/drive_train.hpp"
#include "ropegrip/model/finger_geometry.hpp"
#include "ropegrip_presets.hpp"  // generated: the preset texts

namespace ropegrip::model {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Range {
  double min;
  double max;
  bool min_open;  // true: value must be > min
  bool max_open;  // true: value must be < max
  const char* unit;
};

std::string format_number(double v) {
  std::ostringstream out;
  out.precision(10);
  out << v;
  return out.str();
}

std::string describe(const Range& r) {
  std::string s = "a finite number ";
  s += r.min_open ? "> " : ">= ";
  s += format_number(r.min);
  if (r.max < kInf) {
    s += r.max_open ? " and < " : " and <= ";
    s += format_number(r.max);
  }
  if (r.unit[0] != '\0') s += std::string(" (") + r.unit + ")";
  return s;
}

std::string show(const toml::node& node) {
  std::ostringstream out;
  node.visit([&out](const auto& value) { out << value; });
  return out.str();
}

std::string line_of(const toml::source_region& region) {
  return region.begin.line > 0 ? ":" + std::to_string(region.begin.line) : std::string();
}

// A TOML float or integer that is finite and within the range, into *v.
bool number_in(const toml::node& n, const Range& r, double* v) {
  if (const auto* f = n.as_floating_point()) {
    *v = f->get();
  } else if (const auto* i = n.as_integer()) {
    *v = static_cast<double>(i->get());
  } else {
    return false;
  }
  const bool low = r.min_open ? *v > r.min : *v >= r.min;
  const bool high = r.max_open ? *v < r.max : *v <= r.max;
  return std::isfinite(*v) && low && high;
}

// Reads one TOML table against a fixed list of keys; whatever is left over is
// an unknown key.
class TableReader {
 public:
  TableReader(const toml::table& table, std::string path, const std::string& source)
      : table_(table), path_(std::move(path)), source_(source) {}

  double number(const char* key, const Range& r) {
    const toml::node& n = require(key, describe(r));
    double v = 0.0;
    if (!number_in(n, r, &v)) fail_at(n, key, show(n), describe(r));
    return v;
  }

  // An array of exactly `count` numbers, each within the range.
  std::vector<double> numbers(const char* key, std::size_t count, const Range& r) {
    const std::string expected =
        "an array of " + std::to_string(count) + " numbers, each " + describe(r);
    const toml::node& n = require(key, expected);
    const auto* a = n.as_array();
    if (a == nullptr || a->size() != count) fail_at(n, key, show(n), expected);
    std::vector<double> out;
    for (const toml::node& e : *a) {
      // Which element is wrong, counted from 1 (finger 1, 2, 3).
      double v = 0.0;
      if (!number_in(e, r, &v)) {
        fail_at(n, key, show(n),
                expected + " (element " + std::to_string(out.size() + 1) + " is " + show(e) + ")");
      }
      out.push_back(v);
    }
    return out;
  }

  int integer(const char* key, int min, int max) {
    const std::string expected =
        "an integer from " + std::to_string(min) + " to " + std::to_string(max);
    const toml::node& n = require(key, expected);
    const auto* i = n.as_integer();
    if (i == nullptr || i->get() < min || i->get() > max) fail_at(n, key, show(n), expected);
    return static_cast<int>(i->get());
  }

  std::string choice(const char* key, const std::vector<std::string>& options) {
    std::string expected = "one of";
    for (const auto& o : options) expected += " \"" + o + "\"";
    const toml::node& n = require(key, expected);
    const auto* s = n.as_string();
    if (s == nullptr) fail_at(n, key, show(n), expected);
    for (const auto& o : options) {
      if (s->get() == o) return o;
    }
    fail_at(n, key, show(n), expected);
  }

  std::string optional_string(const char* key, const std::string& fallback) {
    seen_.insert(key);
    const toml::node* n = table_.get(key);
    if (n == nullptr) return fallback;
    const auto* s = n->as_string();
    if (s == nullptr) fail_at(*n, key, show(*n), "a string");
    return s->get();
  }

  // Marks a key as known without reading it (a sub-table read elsewhere).
  void known(const char* key) { seen_.insert(key); }

  // Keys that must not appear (e.g. zigzag keys with a custom routing).
  void forbid(const char* key, const std::string& why) {
    if (const toml::node* n = table_.get(key)) {
      seen_.insert(key);
      throw ConfigError(source_ + line_of(n->source()) + ": " + qualified(key) + " = " + show(*n) +
                        ": not allowed here (" + why + ")");
    }
  }

  const toml::array* array_of_tables(const char* key) {
    seen_.insert(key);
    const toml::node* n = table_.get(key);
    if (n == nullptr) return nullptr;
    const auto* a = n->as_array();
    if (a == nullptr || !a->is_array_of_tables()) {
      fail_at(*n, key, show(*n), "an array of tables [[" + qualified(key) + "]]");
    }
    return a;
  }

  void finish() const {
    std::string known;
    for (const auto& k : seen_) known += (known.empty() ? "" : ", ") + k;
    for (const auto& [k, n] : table_) {
      const std::string key(k.str());
      if (seen_.count(key) == 0) {
        throw ConfigError(source_ + line_of(k.source()) + ": unknown key " + qualified(key) +
                          " = " + show(n) + " (expected one of: " + known + ")");
      }
    }
  }

 private:
  std::string qualified(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  const toml::node& require(const char* key, const std::string& expected) {
    seen_.insert(key);
    const toml::node* n = table_.get(key);
    if (n == nullptr) {
      throw ConfigError(source_ + line_of(table_.source()) + ": missing key " + qualified(key) +
                        ": expected " + expected);
    }
    return *n;
  }

  [[noreturn]] void fail_at(const toml::node& n, const char* key, const std::string& value,
                            const std::string& expected) const {
    throw ConfigError(source_ + line_of(n.source()) + ": " + qualified(key) + " = " + value +
                      ": expected " + expected);
  }

  const toml::table& table_;
  std::string path_;
  const std::string& source_;
  std::set<std::string> seen_;
};

const toml::table& require_table(const toml::table& root, const char* name,
                                 const std::string& source) {
  const toml::node* n = root.get(name);
  if (n == nullptr) throw ConfigError(source + ": missing table [" + std::string(name) + "]");
  const auto* t = n->as_table();
  if (t == nullptr) {
    throw ConfigError(source + line_of(n->source()) + ": " + name + " = " + show(*n) +
                      ": expected a table [" + name + "]");
  }
  return *t;
}

constexpr Range kPositiveLength{0.0, 1000.0, true, false, "mm"};

void read_waypoints(const toml::array& list, const std::string& source, RopeParams& rope) {
  int index = 0;
  for (const toml::node& item : list) {
    ++index;
    const std::string path = "rope.waypoint[" + std::to_string(index) + "]";
    TableReader r(*item.as_table(), path, source);
    RopeWaypoint w;
    const std::string attach = r.choice("attach", {"base", "node"});
    if (attach == "base") {
      w.attachment = WaypointAttachment::kBase;
      w.x_mm = r.number("x_mm", {-1000.0, 1000.0, false, false, "mm"});
      w.y_mm = r.number("y_mm", {-1000.0, 1000.0, false, false, "mm"});
    } else {
      w.attachment = WaypointAttachment::kNode;
      w.node = r.integer("node", 1, 63);
      w.x_mm = r.number("dx_mm", {-1000.0, 1000.0, false, false, "mm"});
      w.y_mm = r.number("dy_mm", {-1000.0, 1000.0, false, false, "mm"});
    }
    w.label = r.optional_string("label", "waypoint " + std::to_string(index));
    r.finish();
    rope.custom_waypoints.push_back(w);
  }
}

// The models assemble dense matrices of the mesh: bound the element count
// (2 flanks of crossbeams + 1 segments and the crossbeams themselves) before
// a 30-crossbeam finger at 64 elements a segment takes 7 GB.
constexpr int kMaxMeshElements = 1000;

void check_mesh_size(const GripperConfig& c) {
  const int segments = 3 * c.finger.crossbeams + 2;
  const int linear =
      MeshRefinement::uniform(c.mesh.elements_per_segment).element_count(c.finger.crossbeams);
  if (linear > kMaxMeshElements) {
    throw ConfigError(
        c.source + ": mesh.elements_per_segment = " + std::to_string(c.mesh.elements_per_segment) +
        " with finger.crossbeams = " + std::to_string(c.finger.crossbeams) + " makes " +
        std::to_string(linear) + " elements (" + std::to_string(segments) +
        " segments); expected at most " + std::to_string(kMaxMeshElements));
  }
  const MeshRefinement& t = c.twin.mesh;
  const int twin = t.element_count(c.finger.crossbeams);
  if (twin > kMaxMeshElements) {
    throw ConfigError(
        c.source +
        ": twin.contact_flank_elements_per_segment = " + std::to_string(t.contact_flank) +
        ", back_flank_elements_per_segment = " + std::to_string(t.back_flank) +
        " and crossbeam_elements = " + std::to_string(t.crossbeam) +
        " with finger.crossbeams = " + std::to_string(c.finger.crossbeams) + " make " +
        std::to_string(twin) + " elements; expected at most " + std::to_string(kMaxMeshElements));
  }
}

// The slider-crank must reach the sleeve at the open angle and keep closing
// the finger over the whole travel.
void check_linkage(const GripperConfig& c) {
  const FingerLinkage l = finger_linkage(c.linkage, c.linkage.pivot_radius_mm);
  const double gap =
      l.pivot_radius_mm - l.lever_length_mm * std::cos(l.open_angle_rad) - l.sleeve_joint_radius_mm;
  if (std::abs(gap) >= l.link_length_mm) {
    throw ConfigError(c.source + ": linkage.link_length_mm = " + format_number(l.link_length_mm) +
                      ": at the open angle the lever end is " + format_number(std::abs(gap)) +
                      " mm from the sleeve joint radially; expected a longer link");
  }
  double dead_angle = 0.0;
  const double dead = dead_point_travel_mm(l, &dead_angle);
  if (l.max_travel_mm >= dead) {
    throw ConfigError(c.source + ": linkage.max_travel_mm = " + format_number(l.max_travel_mm) +
                      ": the slider-crank reaches its dead point (finger at " +
                      format_number(std::round(rad_to_deg(dead_angle) * 10.0) / 10.0) +
                      " deg) after " + format_number(std::round(dead * 100.0) / 100.0) +
                      " mm of travel; expected less");
  }
}

GripperConfig parse_table(const toml::table& root, const std::string& source) {
  GripperConfig c;
  c.source = source;
  {
    TableReader r(require_table(root, "finger", source), "finger", source);
    c.finger.height_mm = r.number("height_mm", {10.0, 1000.0, false, false, "mm"});
    c.finger.base_width_mm = r.number("base_width_mm", {1.0, 1000.0, false, false, "mm"});
    c.finger.crossbeams = r.integer("crossbeams", 1, 30);
    c.finger.flank_thickness_mm = r.number("flank_thickness_mm", {0.0, 100.0, true, false, "mm"});
    c.finger.crossbeam_thickness_mm =
        r.number("crossbeam_thickness_mm", {0.0, 100.0, true, false, "mm"});
    c.finger.width_mm = r.number("width_mm", kPositiveLength);
    r.finish();
  }
  {
    TableReader r(require_table(root, "material", source), "material", source);
    c.material.youngs_modulus_mpa = r.number("youngs_modulus_mpa", {0.0, 1e6, true, false, "MPa"});
    c.material.poisson_ratio = r.number("poisson_ratio", {0.0, 0.5, false, true, ""});
    const std::vector<double> factors =
        r.numbers("finger_modulus_factors", kFingerCount, {0.5, 2.0, false, false, ""});
    for (int i = 0; i < kFingerCount; ++i)
      c.material.finger_modulus_factors[static_cast<std::size_t>(i)] =
          factors[static_cast<std::size_t>(i)];
    r.finish();
  }
  {
    TableReader r(require_table(root, "mesh", source), "mesh", source);
    c.mesh.elements_per_segment = r.integer("elements_per_segment", 1, 64);
    r.finish();
  }
  {
    TableReader r(require_table(root, "rope", source), "rope", source);
    const std::string routing = r.choice("routing", {"zigzag", "custom"});
    const toml::array* waypoints = r.array_of_tables("waypoint");
    if (routing == "zigzag") {
      c.rope.routing = RopeRouting::kZigzag;
      c.rope.anchor_inset_mm = r.number("anchor_inset_mm", {0.0, 1000.0, true, true, "mm"});
      c.rope.hole_inset_mm = r.number("hole_inset_mm", kPositiveLength);
      c.rope.exit_above_top_crossbeam_mm = r.number("exit_above_top_crossbeam_mm", kPositiveLength);
      c.rope.eyelet_standoff_mm = r.number("eyelet_standoff_mm", kPositiveLength);
      if (waypoints != nullptr) {
        throw ConfigError(source + line_of(waypoints->source()) +
                          ": [[rope.waypoint]] given but rope.routing = \"zigzag\"; expected "
                          "rope.routing = \"custom\" to use an explicit waypoint list");
      }
    } else {
      c.rope.routing = RopeRouting::kCustom;
      const std::string why = "only with rope.routing = \"zigzag\"";
      r.forbid("anchor_inset_mm", why);
      r.forbid("hole_inset_mm", why);
      r.forbid("exit_above_top_crossbeam_mm", why);
      r.forbid("eyelet_standoff_mm", why);
      if (waypoints == nullptr || waypoints->size() < 2) {
        throw ConfigError(source + line_of(root["rope"].node()->source()) +
                          ": rope.routing = \"custom\" needs at least two [[rope.waypoint]] "
                          "tables");
      }
    }
    // Below half a millimetre no rope wraps a pulley (and 1e-300 read every
    // code as 0 without a word).
    c.rope.pulley_radius_mm = r.number("pulley_radius_mm", {0.5, 100.0, false, false, "mm"});
    c.rope.spring_tension_n = r.number("spring_tension_n", {0.0, 100.0, false, false, "N"});
    if (waypoints != nullptr && c.rope.routing == RopeRouting::kCustom) {
      read_waypoints(*waypoints, source, c.rope);
    }
    r.finish();
  }
  {
    TableReader r(require_table(root, "sensor", source), "sensor", source);
    c.sensor.adc_bits = r.integer("adc_bits", 6, 24);
    // An angle sensor spans at least a degree (1e-300 made every count 2e308
    // counts/rad and "no blind spots").
    c.sensor.range_deg = r.number("range_deg", {1.0, 3600.0, false, false, "deg"});
    c.sensor.noise_lsb = r.number("noise_lsb", {0.0, 1000.0, false, false, "ADC counts"});
    c.sensor.blind_spot_counts_per_n =
        r.number("blind_spot_counts_per_n", {0.0, 1e6, false, false, "counts/N"});
    r.finish();
  }
  {
    TableReader r(require_table(root, "drive", source), "drive", source);
    c.drive.steps_per_rev = r.integer("steps_per_rev", 1, 100000);
    c.drive.microsteps = r.integer("microsteps", 1, 256);
    c.drive.lead_mm_per_rev = r.number("lead_mm_per_rev", {0.0, 100.0, true, false, "mm"});
    c.drive.backlash_mm = r.number("backlash_mm", {0.0, 10.0, false, false, "mm"});
    r.finish();
  }
  {
    TableReader r(require_table(root, "linkage", source), "linkage", source);
    c.linkage.pivot_radius_mm = r.number("pivot_radius_mm", kPositiveLength);
    c.linkage.lever_length_mm = r.number("lever_length_mm", kPositiveLength);
    c.linkage.link_length_mm = r.number("link_length_mm", kPositiveLength);
    c.linkage.sleeve_joint_radius_mm =
        r.number("sleeve_joint_radius_mm", {0.0, 1000.0, false, false, "mm"});
    c.linkage.open_angle_deg = r.number("open_angle_deg", {-80.0, 80.0, false, false, "deg"});
    c.linkage.max_travel_mm = r.number("max_travel_mm", kPositiveLength);
    r.finish();
  }
  {
    TableReader r(require_table(root, "grasp", source), "grasp", source);
    c.grasp.control_rate_hz = r.number("control_rate_hz", {1.0, 100000.0, false, false, "Hz"});
    c.grasp.closing_speed_mm_per_s =
        r.number("closing_speed_mm_per_s", {0.0, 1000.0, true, false, "mm/s"});
    c.grasp.acceleration_mm_per_s2 =
        r.number("acceleration_mm_per_s2", {0.0, 1e6, true, false, "mm/s^2"});
    c.grasp.final_force_n = r.number("final_force_n", {0.0, 1000.0, true, false, "N"});
    c.grasp.hold_s = r.number("hold_s", {0.0, 3600.0, false, false, "s"});
    r.finish();
  }
  {
    TableReader r(require_table(root, "twin", source), "twin", source);
    r.forbid("elements_per_segment",
             "the twin's mesh is graded: contact_flank_elements_per_segment, "
             "back_flank_elements_per_segment and crossbeam_elements (docs/twin.md, \"Mesh of the "
             "twin\")");
    c.twin.mesh.contact_flank = r.integer("contact_flank_elements_per_segment", 1, 64);
    c.twin.mesh.back_flank = r.integer("back_flank_elements_per_segment", 1, 64);
    c.twin.mesh.crossbeam = r.integer("crossbeam_elements", 1, 64);
    c.twin.modulus_spread = r.number("modulus_spread", {0.0, 0.5, false, true, ""});
    c.twin.pivot_spread_mm = r.number("pivot_spread_mm", {0.0, 10.0, false, false, "mm"});
    c.twin.sensor_offset_counts =
        r.number("sensor_offset_counts", {0.0, 16777216.0, false, false, "ADC counts"});
    c.twin.sensor_offset_spread_counts =
        r.number("sensor_offset_spread_counts", {0.0, 16777216.0, false, false, "ADC counts"});
    c.twin.reference_noise_n = r.number("reference_noise_n", {0.0, 100.0, false, false, "N"});
    c.twin.rigid_contact_stiffness_n_per_mm =
        r.number("rigid_contact_stiffness_n_per_mm", {0.0, 1e9, true, false, "N/mm"});
    c.twin.friction_coefficient = r.number("friction_coefficient", {0.0, 5.0, false, false, ""});
    r.finish();
  }
  TableReader top(root, "", source);
  for (const char* t :
       {"finger", "material", "mesh", "rope", "sensor", "drive", "linkage", "grasp", "twin"}) {
    top.known(t);
  }
  top.finish();
  // Geometry that cannot exist is a configuration error too.
  (void)build_finger_geometry(c);
  check_linkage(c);
  check_mesh_size(c);
  return c;
}

}  // namespace

namespace {

toml::table parse_toml(std::string_view text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw ConfigError(source + line_of(e.source()) +
                      ": not valid TOML: " + std::string(e.description()));
  }
}

}  // namespace

std::string edit_config_text(std::string_view text, const std::string& source,
                             const std::vector<ConfigEdit>& edits) {
  const toml::table root = parse_toml(text, source);
  // toml++ gives lines and columns (1-based, columns in code points, a
  // UTF-8 byte-order mark not counted): back to byte offsets through the
  // line starts and the UTF-8 lead bytes.
  const bool bom = text.substr(0, 3) == "\xEF\xBB\xBF";
  std::vector<std::size_t> line_start = {bom ? 3u : 0u};
  for (std::size_t i = 0; i < text.size(); ++i)
    if (text[i] == '\n') line_start.push_back(i + 1);
  const auto offset_of = [&](const toml::source_position& p) -> std::size_t {
    if (p.line == 0 || p.line > line_start.size()) return std::string_view::npos;
    std::size_t at = line_start[p.line - 1];
    for (toml::source_index column = 1; column < p.column && at < text.size(); ++column) {
      ++at;
      while (at < text.size() && (static_cast<unsigned char>(text[at]) & 0xC0u) == 0x80u) ++at;
    }
    return at;
  };
  struct Splice {
    std::size_t from, to;  // bytes [from, to) become `with`
    std::string with;
    std::size_t order;  // the edit's index; notes at one line start keep the edits' order
  };
  std::vector<Splice> splices;
  for (std::size_t k = 0; k < edits.size(); ++k) {
    const ConfigEdit& e = edits[k];
    // The value must be one TOML value, and the note comment lines: neither
    // may bring keys of its own into the file.
    bool one_value = false;
    try {
      one_value = toml::parse("x = " + e.value_toml + "\n").size() == 1;
    } catch (const toml::parse_error&) {
      one_value = false;
    }
    if (!one_value)
      throw ConfigError(source + ": the new value of " + e.path + " (" + e.value_toml +
                        ") is not one TOML value");
    for (std::size_t at = 0; !e.note.empty() && at != std::string::npos;) {
      if (e.note[at] != '#')
        throw ConfigError(source + ": the note for " + e.path +
                          " must be comment lines, each starting with '#'");
      at = e.note.find('\n', at);
      if (at != std::string::npos) ++at;
      if (at == e.note.size()) break;
    }
    // Walk the dotted path: the note goes above the statement that writes
    // the value, the line of its last key in a table that is not inline (a
    // value inside an inline table or an array may start lines below it).
    const toml::table* parent = &root;
    const toml::node* n = nullptr;
    const toml::key* statement_key = nullptr;
    for (std::size_t from = 0; from <= e.path.size();) {
      const std::size_t dot = std::min(e.path.find('.', from), e.path.size());
      const std::string part = e.path.substr(from, dot - from);
      from = dot + 1;
      if (!parent) {
        n = nullptr;
        break;
      }
      const auto it = parent->find(part);
      if (it == parent->end()) {
        n = nullptr;
        break;
      }
      if (!parent->is_inline()) statement_key = &it->first;
      n = &it->second;
      parent = n->as_table();
    }
    if (!n || !statement_key) throw ConfigError(source + ": no key " + e.path + " to set");
    if (n->is_table() || n->is_array_of_tables())
      throw ConfigError(source + ": " + e.path + " is a table, not a value to set");
    const std::size_t from = offset_of(n->source().begin);
    const std::size_t to = offset_of(n->source().end);
    if (from == std::string_view::npos || to == std::string_view::npos || to < from)
      throw ConfigError(source + ": cannot find where " + e.path + " is written");
    splices.push_back({from, to, e.value_toml, k});
    if (!e.note.empty()) {
      const toml::source_index line = statement_key->source().begin.line;
      if (line == 0 || line > line_start.size())
        throw ConfigError(source + ": cannot find where " + e.path + " is written");
      const std::size_t at = line_start[line - 1];
      // The file's own line ending.
      const std::size_t eol = text.find('\n', at);
      const bool crlf = eol != std::string_view::npos && eol > at && text[eol - 1] == '\r';
      std::string note = e.note;
      if (crlf) {
        for (std::size_t i = note.find('\n'); i != std::string::npos; i = note.find('\n', i + 2))
          note.insert(i, 1, '\r');
      }
      splices.push_back({at, at, note + (crlf ? "\r\n" : "\n"), k});
    }
  }
  // From the end back, so that earlier offsets stay valid.
  std::sort(splices.begin(), splices.end(), [](const Splice& a, const Splice& b) {
    if (a.from != b.from) return a.from > b.from;
    return a.order > b.order;
  });
  std::string out(text);
  std::size_t limit = out.size();
  std::size_t last = edits.size();
  for (const Splice& s : splices) {
    if (s.to > limit) {
      throw ConfigError(source + ": the edits of " + edits[s.order].path + " and " +
                        edits[last].path + " overlap");
    }
    out.replace(s.from, s.to - s.from, s.with);
    limit = s.from;
    last = s.order;
  }
  return out;
}

GripperConfig parse_gripper_config(std::string_view text, const std::string& source) {
  const toml::table root = parse_toml(text, source);
  return parse_table(root, source);
}

std::string read_config_text(const std::string& path) {
  // A configuration is a few kilobytes; more than a mebibyte is not one
  // (/dev/zero used to be read until memory ran out).
  constexpr std::size_t kMaxConfigBytes = 1 << 20;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path + ": is a directory; expected a configuration file (TOML)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open the configuration file");
  std::string text(kMaxConfigBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw ConfigError(path + ": cannot read the configuration file");
  const auto size = static_cast<std::size_t>(in.gcount());
  if (size > kMaxConfigBytes)
    throw ConfigError(path + ": more than " + std::to_string(kMaxConfigBytes) +
                      " bytes; expected a configuration file (TOML, a few kilobytes)");
  text.resize(size);
  return text;
}

GripperConfig load_gripper_config(const std::string& path) {
  return parse_gripper_config(read_config_text(path), path);
}

std::vector<std::string> preset_names() {
  std::vector<std::string> names;
  for (const auto& p : generated::kPresets) names.emplace_back(p.name);
  return names;
}

std::string_view preset_text(std::string_view name) {
  for (const auto& p : generated::kPresets) {
    if (p.name == name) return p.text;
  }
  std::string known;
  for (const auto& p : generated::kPresets)
    known += (known.empty() ? "" : ", ") + std::string(p.name);
  throw ConfigError("preset '" + std::string(name) + "' does not exist (expected one of: " + known +
                    ")");
}

GripperConfig load_preset(std::string_view name) {
  return parse_gripper_config(preset_text(name), "preset:" + std::string(name));
}

std::string to_toml(const GripperConfig& c) {
  toml::table root;
  root.insert("finger", toml::table{{"height_mm", c.finger.height_mm},
                                    {"base_width_mm", c.finger.base_width_mm},
                                    {"crossbeams", c.finger.crossbeams},
                                    {"flank_thickness_mm", c.finger.flank_thickness_mm},
                                    {"crossbeam_thickness_mm", c.finger.crossbeam_thickness_mm},
                                    {"width_mm", c.finger.width_mm}});
  toml::array finger_factors;
  for (double f : c.material.finger_modulus_factors) finger_factors.push_back(f);
  root.insert("material", toml::table{{"youngs_modulus_mpa", c.material.youngs_modulus_mpa},
                                      {"poisson_ratio", c.material.poisson_ratio},
                                      {"finger_modulus_factors", finger_factors}});
  root.insert("mesh", toml::table{{"elements_per_segment", c.mesh.elements_per_segment}});
  toml::table rope{{"pulley_radius_mm", c.rope.pulley_radius_mm},
                   {"spring_tension_n", c.rope.spring_tension_n}};
  if (c.rope.routing == RopeRouting::kZigzag) {
    rope.insert("routing", "zigzag");
    rope.insert("anchor_inset_mm", c.rope.anchor_inset_mm);
    rope.insert("hole_inset_mm", c.rope.hole_inset_mm);
    rope.insert("exit_above_top_crossbeam_mm", c.rope.exit_above_top_crossbeam_mm);
    rope.insert("eyelet_standoff_mm", c.rope.eyelet_standoff_mm);
  } else {
    rope.insert("routing", "custom");
    toml::array list;
    for (const RopeWaypoint& w : c.rope.custom_waypoints) {
      toml::table t;
      if (w.attachment == WaypointAttachment::kBase) {
        t.insert("attach", "base");
        t.insert("x_mm", w.x_mm);
        t.insert("y_mm", w.y_mm);
      } else {
        t.insert("attach", "node");
        t.insert("node", w.node);
        t.insert("dx_mm", w.x_mm);
        t.insert("dy_mm", w.y_mm);
      }
      t.insert("label", w.label);
      list.push_back(std::move(t));
    }
    rope.insert("waypoint", std::move(list));
  }
  root.insert("rope", std::move(rope));
  root.insert("sensor", toml::table{{"adc_bits", c.sensor.adc_bits},
                                    {"range_deg", c.sensor.range_deg},
                                    {"noise_lsb", c.sensor.noise_lsb},
                                    {"blind_spot_counts_per_n", c.sensor.blind_spot_counts_per_n}});
  root.insert("drive", toml::table{{"steps_per_rev", c.drive.steps_per_rev},
                                   {"microsteps", c.drive.microsteps},
                                   {"lead_mm_per_rev", c.drive.lead_mm_per_rev},
                                   {"backlash_mm", c.drive.backlash_mm}});
  root.insert("linkage", toml::table{{"pivot_radius_mm", c.linkage.pivot_radius_mm},
                                     {"lever_length_mm", c.linkage.lever_length_mm},
                                     {"link_length_mm", c.linkage.link_length_mm},
                                     {"sleeve_joint_radius_mm", c.linkage.sleeve_joint_radius_mm},
                                     {"open_angle_deg", c.linkage.open_angle_deg},
                                     {"max_travel_mm", c.linkage.max_travel_mm}});
  root.insert("grasp", toml::table{{"control_rate_hz", c.grasp.control_rate_hz},
                                   {"closing_speed_mm_per_s", c.grasp.closing_speed_mm_per_s},
                                   {"acceleration_mm_per_s2", c.grasp.acceleration_mm_per_s2},
                                   {"final_force_n", c.grasp.final_force_n},
                                   {"hold_s", c.grasp.hold_s}});
  root.insert(
      "twin",
      toml::table{{"contact_flank_elements_per_segment", c.twin.mesh.contact_flank},
                  {"back_flank_elements_per_segment", c.twin.mesh.back_flank},
                  {"crossbeam_elements", c.twin.mesh.crossbeam},
                  {"modulus_spread", c.twin.modulus_spread},
                  {"pivot_spread_mm", c.twin.pivot_spread_mm},
                  {"sensor_offset_counts", c.twin.sensor_offset_counts},
                  {"sensor_offset_spread_counts", c.twin.sensor_offset_spread_counts},
                  {"reference_noise_n", c.twin.reference_noise_n},
                  {"rigid_contact_stiffness_n_per_mm", c.twin.rigid_contact_stiffness_n_per_mm},
                  {"friction_coefficient", c.twin.friction_coefficient}});
  std::ostringstream out;
  out << root << "\n";
  return out.str();
}

}  // namespace ropegrip::model
