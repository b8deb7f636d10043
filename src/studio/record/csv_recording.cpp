#include "ropegrip/studio/record/csv_recording.hpp"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>

namespace ropegrip::studio::record {
namespace p = ropegrip::protocol;

namespace {

constexpr int kFingers = p::kFingerCount;

enum Column : int {
  kHostTime = 0,
  kKind,
  kSequence,
  kTimeUs,
  kState,
  kMicrosteps,
  kFingerBase,                              // 9 per finger
  kTruthBase = kFingerBase + 9 * kFingers,  // 4 per finger
  kEventKind = kTruthBase + 4 * kFingers,
  kEventFinger,
  kEventCode,
  kColumnCount,
};
constexpr int kFingerColumns = 9;
constexpr int kTruthColumns = 4;

std::vector<std::string> make_columns() {
  std::vector<std::string> c = {"host_time_s", "kind",  "sequence",
                                "time_us",     "state", "microsteps"};
  for (int k = 0; k < kFingers; ++k) {
    const std::string f = "f" + std::to_string(k) + "_";
    for (const char* n : {"adc_code", "contact", "node", "position_mm", "force_n", "confidence",
                          "flags", "object_compliance_mm_per_n", "object_sigma_mm_per_n"})
      c.push_back(f + n);
  }
  for (int k = 0; k < kFingers; ++k) {
    const std::string t = "t" + std::to_string(k) + "_";
    for (const char* n : {"reference_force_n", "true_force_n", "true_position_mm", "in_contact"})
      c.push_back(t + n);
  }
  for (const char* n : {"event_kind", "event_finger", "event_code"}) c.push_back(n);
  return c;
}

std::string join_columns() {
  std::string line;
  for (const std::string& c : csv_columns()) {
    if (!line.empty()) line += ',';
    line += c;
  }
  return line;
}

// One more cell: its separator, then the value.
void put_float(std::string& row, float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, ",%.9g", static_cast<double>(v));  // exact for a float
  row += buf;
}

template <class Int>
void put_int(std::string& row, Int v) {
  row += ',';
  row += std::to_string(v);
}

// Row prefix: host time, kind, sequence, time_us.
std::string start_row(double host_time_s, const char* kind, std::uint16_t sequence,
                      std::uint32_t time_us) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6f,%s,%u,%u", host_time_s, kind, sequence, time_us);
  return buf;
}

void pad_to(std::string& row, int columns_done, int target) {
  for (int c = columns_done; c < target; ++c) row += ',';
}

bool single_line(const std::string& s) {
  return s.find('\n') == std::string::npos && s.find('\r') == std::string::npos;
}

}  // namespace

const std::vector<std::string>& csv_columns() {
  static const std::vector<std::string> columns = make_columns();
  return columns;
}

CsvRecorder::~CsvRecorder() {
  if (out_.is_open()) out_.close();  // no throw from a destructor; close() reports errors
}

void CsvRecorder::open(const std::string& path, const RecordingMetadata& m) {
  if (out_.is_open()) close();
  for (const auto& [field, value] : {std::pair<const char*, const std::string*>{"date", &m.date},
                                     {"source", &m.source},
                                     {"config", &m.config},
                                     {"firmware_version", &m.firmware_version}}) {
    if (!single_line(*value)) {
      throw RecordingError("recording " + path + ": metadata " + field +
                           " holds a line break; expected one line");
    }
  }
  out_.open(path, std::ios::out | std::ios::trunc);
  if (!out_) throw RecordingError("recording " + path + ": cannot create the file for writing");
  path_ = path;
  rows_ = 0;
  char caps[16];
  std::snprintf(caps, sizeof caps, "0x%08x", m.capabilities);
  out_ << kMagicLine << '\n'
       << "# format_version: " << kFormatVersion << '\n'
       << "# date: " << m.date << '\n'
       << "# source: " << m.source << '\n'
       << "# config: " << m.config << '\n'
       << "# firmware_version: " << m.firmware_version << '\n'
       << "# protocol_version: " << m.protocol_version << '\n'
       << "# capabilities: " << caps << '\n'
       << join_columns() << '\n';
  check_stream("header");
}

void CsvRecorder::check_stream(const char* what) {
  if (!out_) {
    out_.close();
    throw RecordingError("recording " + path_ + ": writing the " + what +
                         " failed (disk full or the file was removed?)");
  }
}

void CsvRecorder::write_telemetry(double host_time_s, std::uint16_t sequence,
                                  const p::Telemetry& t) {
  if (!out_.is_open()) return;
  std::string row = start_row(host_time_s, "telemetry", sequence, t.time_us);
  put_int(row, static_cast<unsigned>(t.state));
  put_int(row, t.microsteps);
  for (const p::FingerTelemetry& f : t.fingers) {
    put_int(row, f.adc_code);
    put_int(row, static_cast<unsigned>(f.contact));
    put_int(row, f.node);
    put_float(row, f.position_mm);
    put_float(row, f.force_n);
    put_float(row, f.confidence);
    put_int(row, static_cast<unsigned>(f.flags));
    put_float(row, f.object_compliance_mm_per_n);
    put_float(row, f.object_sigma_mm_per_n);
  }
  pad_to(row, kTruthBase, kColumnCount);
  finish_row(row);
}

void CsvRecorder::write_truth(double host_time_s, std::uint16_t sequence, const p::PlantTruth& t) {
  if (!out_.is_open()) return;
  std::string row = start_row(host_time_s, "plant_truth", sequence, t.time_us);
  pad_to(row, kState, kTruthBase);
  for (const p::FingerTruth& f : t.fingers) {
    put_float(row, f.reference_force_n);
    put_float(row, f.true_force_n);
    put_float(row, f.true_position_mm);
    put_int(row, static_cast<unsigned>(f.in_contact));
  }
  pad_to(row, kEventKind, kColumnCount);
  finish_row(row);
}

void CsvRecorder::write_event(double host_time_s, std::uint16_t sequence, const p::Event& e) {
  if (!out_.is_open()) return;
  std::string row = start_row(host_time_s, "event", sequence, e.time_us);
  pad_to(row, kState, kEventKind);
  put_int(row, static_cast<unsigned>(e.kind));
  put_int(row, static_cast<unsigned>(e.finger));
  put_int(row, e.code);
  finish_row(row);
}

void CsvRecorder::finish_row(const std::string& row) {
  out_ << row << '\n';
  ++rows_;
  check_stream("rows");
}

void CsvRecorder::close() {
  if (!out_.is_open()) return;
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok) throw RecordingError("recording " + path_ + ": flushing failed (disk full?)");
}

// --- reading ---------------------------------------------------------------

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  out.push_back(cell);
  return out;
}

std::string shown(const std::string& s) {
  return s.size() > 40 ? "'" + s.substr(0, 40) + "…'" : "'" + s + "'";
}

}  // namespace

RecordingReader::RecordingReader(const std::string& path) : in_(path), path_(path) {
  if (!in_) throw RecordingError("recording " + path + ": cannot open the file for reading");
  std::string line;
  auto get = [&] {
    if (!std::getline(in_, line)) return false;
    ++line_;
    if (!line.empty() && line.back() == '\r') line.pop_back();  // written on Windows
    return true;
  };
  if (!get()) fail("the file is empty; expected a ropegrip studio recording");
  if (line != kMagicLine) {
    fail("line 1 = " + shown(line) + ": not a ropegrip studio recording (expected '" + kMagicLine +
         "')");
  }
  bool have_version = false;
  while (get()) {
    if (line.rfind("# ", 0) != 0) break;
    const std::size_t colon = line.find(": ");
    if (colon == std::string::npos) continue;  // a comment
    const std::string key = line.substr(2, colon - 2), value = line.substr(colon + 2);
    if (key == "format_version") {
      if (value != std::to_string(kFormatVersion)) {
        fail("format_version = " + shown(value) + ": this studio reads version " +
             std::to_string(kFormatVersion));
      }
      have_version = true;
    } else if (key == "date") {
      metadata_.date = value;
    } else if (key == "source") {
      metadata_.source = value;
    } else if (key == "config") {
      metadata_.config = value;
    } else if (key == "firmware_version") {
      metadata_.firmware_version = value;
    } else if (key == "protocol_version") {
      char* end = nullptr;
      const long v = std::strtol(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || v < 0 || v > 255)
        fail("protocol_version = " + shown(value) + ": expected 0 … 255");
      metadata_.protocol_version = static_cast<int>(v);
    } else if (key == "capabilities") {
      char* end = nullptr;
      const unsigned long long v = std::strtoull(value.c_str(), &end, 16);
      if (value.empty() || *end != '\0' || v > 0xFFFFFFFFull)
        fail("capabilities = " + shown(value) + ": expected a 32-bit hex number (0x0000000f)");
      metadata_.capabilities = static_cast<std::uint32_t>(v);
    }
  }
  if (!have_version) fail("no '# format_version:' line in the header");
  if (line.rfind("# ", 0) == 0) fail("the file ends in its header: no column names");
  if (line != join_columns()) {
    const std::vector<std::string> got = split(line);
    const std::vector<std::string>& want = csv_columns();
    for (std::size_t c = 0; c < want.size(); ++c) {
      if (c >= got.size())
        fail("column " + std::to_string(c + 1) + " (" + want[c] + ") is missing");
      if (got[c] != want[c]) {
        fail("column " + std::to_string(c + 1) + " = " + shown(got[c]) + ": expected '" + want[c] +
             "'");
      }
    }
    fail("the header has " + std::to_string(got.size()) + " columns; expected " +
         std::to_string(want.size()));
  }
}

void RecordingReader::fail(const std::string& what) const {
  throw RecordingError(path_ + ":" + std::to_string(line_) + ": " + what);
}

namespace {

struct Row {
  const std::vector<std::string>& cells;
  const std::function<void(const std::string&)>& fail;

  const std::string& cell(int c) const { return cells[static_cast<std::size_t>(c)]; }
  std::string what(int c) const {
    return "column " + csv_columns()[static_cast<std::size_t>(c)] + " = " + shown(cell(c));
  }
  long long integer(int c, long long lo, long long hi) const {
    const std::string& s = cell(c);
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0' || errno == ERANGE || v < lo || v > hi) {
      fail(what(c) + ": expected an integer " + std::to_string(lo) + " … " + std::to_string(hi));
    }
    return v;
  }
  float real(int c) const {
    const std::string& s = cell(c);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(v) ||
        std::abs(v) > static_cast<double>(std::numeric_limits<float>::max())) {
      fail(what(c) + ": expected a finite number");
    }
    return static_cast<float>(v);
  }
};

}  // namespace

bool RecordingReader::next(RecordedFrame* out) {
  std::string line;
  while (true) {
    if (!std::getline(in_, line)) return false;
    ++line_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty()) break;
  }
  const std::vector<std::string> cells = split(line);
  if (cells.size() != static_cast<std::size_t>(kColumnCount)) {
    fail("the row has " + std::to_string(cells.size()) + " columns; expected " +
         std::to_string(kColumnCount));
  }
  const std::function<void(const std::string&)> failer = [this](const std::string& m) { fail(m); };
  const Row row{cells, failer};
  RecordedFrame f;
  {
    const std::string& s = row.cell(kHostTime);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(v))
      fail(row.what(kHostTime) + ": expected a finite number");
    f.host_time_s = v;
  }
  f.sequence = static_cast<std::uint16_t>(row.integer(kSequence, 0, 0xFFFF));
  const auto time_us = static_cast<std::uint32_t>(row.integer(kTimeUs, 0, 0xFFFFFFFFll));
  const std::string& kind = row.cell(kKind);
  p::Status check = p::Status::kOk;
  if (kind == "telemetry") {
    f.kind = RecordedFrame::Kind::kTelemetry;
    p::Telemetry& t = f.telemetry;
    t.time_us = time_us;
    t.state = static_cast<p::GripperState>(
        row.integer(kState, 0, static_cast<long long>(p::GripperState::kHoming)));
    t.microsteps = static_cast<std::int32_t>(row.integer(kMicrosteps, INT32_MIN, INT32_MAX));
    for (int k = 0; k < kFingers; ++k) {
      p::FingerTelemetry& fi = t.fingers[static_cast<std::size_t>(k)];
      const int c = kFingerBase + kFingerColumns * k;
      fi.adc_code = static_cast<std::uint16_t>(row.integer(c, 0, 0xFFFF));
      fi.contact = static_cast<std::uint8_t>(row.integer(c + 1, 0, 1));
      fi.node = static_cast<std::int16_t>(row.integer(c + 2, INT16_MIN, INT16_MAX));
      fi.position_mm = row.real(c + 3);
      fi.force_n = row.real(c + 4);
      fi.confidence = row.real(c + 5);
      fi.flags = static_cast<std::uint8_t>(row.integer(c + 6, 0, 0xFF));
      fi.object_compliance_mm_per_n = row.real(c + 7);
      fi.object_sigma_mm_per_n = row.real(c + 8);
    }
    check = p::check_message(t);
  } else if (kind == "plant_truth") {
    f.kind = RecordedFrame::Kind::kPlantTruth;
    f.truth.time_us = time_us;
    for (int k = 0; k < kFingers; ++k) {
      p::FingerTruth& fi = f.truth.fingers[static_cast<std::size_t>(k)];
      const int c = kTruthBase + kTruthColumns * k;
      fi.reference_force_n = row.real(c);
      fi.true_force_n = row.real(c + 1);
      fi.true_position_mm = row.real(c + 2);
      fi.in_contact = static_cast<std::uint8_t>(row.integer(c + 3, 0, 1));
    }
    check = p::check_message(f.truth);
  } else if (kind == "event") {
    f.kind = RecordedFrame::Kind::kEvent;
    f.event.time_us = time_us;
    f.event.kind = static_cast<p::EventKind>(
        row.integer(kEventKind, 0, static_cast<long long>(p::EventKind::kFault)));
    const long long finger = row.integer(kEventFinger, 0, 0xFF);
    if (finger >= kFingers && finger != p::kNoFinger) {
      fail(row.what(kEventFinger) + ": expected 0 … " + std::to_string(kFingers - 1) +
           " or 255 (no finger)");
    }
    f.event.finger = static_cast<std::uint8_t>(finger);
    f.event.code = static_cast<std::uint16_t>(row.integer(kEventCode, 0, 0xFFFF));
    check = p::check_message(f.event);
  } else {
    fail(row.what(kKind) + ": expected telemetry, plant_truth or event");
  }
  if (check != p::Status::kOk) fail("the " + kind + " row holds a value the protocol refuses");
  *out = f;
  return true;
}

Recording read_recording(const std::string& path) {
  RecordingReader reader(path);
  Recording r;
  r.metadata = reader.metadata();
  RecordedFrame f;
  while (reader.next(&f)) r.frames.push_back(f);
  return r;
}

void replay_frame(const RecordedFrame& f, model::SessionModel& m) {
  switch (f.kind) {
    case RecordedFrame::Kind::kTelemetry:
      m.add_telemetry(f.telemetry, f.sequence);
      return;
    case RecordedFrame::Kind::kPlantTruth:
      m.add_plant_truth(f.truth);
      return;
    case RecordedFrame::Kind::kEvent:
      m.add_event(f.event);
      return;
  }
}

std::uint64_t replay(RecordingReader& reader, model::SessionModel& m) {
  std::uint64_t n = 0;
  RecordedFrame f;
  while (reader.next(&f)) {
    replay_frame(f, m);
    ++n;
  }
  return n;
}

std::uint64_t replay(const Recording& r, model::SessionModel& m) {
  for (const RecordedFrame& f : r.frames) replay_frame(f, m);
  return r.frames.size();
}

}  // namespace ropegrip::studio::record
