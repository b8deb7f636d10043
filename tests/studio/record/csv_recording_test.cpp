// Recording: what is recorded replays into the same series and log; the
// header carries the metadata; every kind of bad file is refused with the
// file, line, column and value named.
#include "ropegrip/studio/record/csv_recording.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "../support/fake_device.hpp"

namespace ropegrip::studio::record {
namespace {

namespace p = ropegrip::protocol;
using model::SessionModel;
using testing::synthetic_telemetry;
using testing::synthetic_truth;

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "ropegrip_" + name + "_" + std::to_string(::getpid()) + ".csv";
}

RecordingMetadata metadata() {
  RecordingMetadata m;
  m.date = "2026-12-14T10:00:00Z";
  m.source = "virtual gripper: ropegrip-sil --pty --diameter-mm 90";
  m.config = "config/presets/paper.toml";
  m.firmware_version = "ropegrip-0.1.0";
  m.capabilities = 0x5;
  return m;
}

// Records a session while feeding model `live`; returns the file.
std::string record_session(SessionModel& live) {
  const std::string path = temp_path("session");
  CsvRecorder rec;
  rec.open(path, metadata());
  std::uint16_t seq = 0;
  for (int k = 0; k < 400; ++k) {
    p::Telemetry t = synthetic_telemetry(k);
    t.fingers[0].position_mm = 21.123456789f + 1e-3f * static_cast<float>(k);  // full precision
    rec.write_telemetry(0.001 * k, seq, t);
    live.add_telemetry(t, seq++);
    if (k % 3 != 0) {  // some frames without their truth
      const p::PlantTruth truth = synthetic_truth(t);
      rec.write_truth(0.001 * k, seq++, truth);
      live.add_plant_truth(truth);
    }
    if (k == 130 || k == 390) {
      p::Event e;
      e.kind = k == 130 ? p::EventKind::kContact : p::EventKind::kLimit;
      e.finger = k == 130 ? 2 : p::kNoFinger;
      e.time_us = t.time_us;
      rec.write_event(0.001 * k, seq++, e);
      live.add_event(e);
    }
  }
  EXPECT_EQ(rec.rows(), 400u + 266u + 2u);
  rec.close();
  return path;
}

bool same_float(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}
bool same_double(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

TEST(CsvRecording, ReplayGivesTheSameSeriesAndLog) {
  SessionModel live;
  const std::string path = record_session(live);
  const Recording r = read_recording(path);
  EXPECT_EQ(r.metadata.date, metadata().date);
  EXPECT_EQ(r.metadata.source, metadata().source);
  EXPECT_EQ(r.metadata.config, metadata().config);
  EXPECT_EQ(r.metadata.firmware_version, "ropegrip-0.1.0");
  EXPECT_EQ(r.metadata.protocol_version, 1);
  EXPECT_EQ(r.metadata.capabilities, 0x5u);
  EXPECT_EQ(r.frames.size(), 668u);

  SessionModel replayed;
  EXPECT_EQ(replay(r, replayed), 668u);
  ASSERT_EQ(replayed.samples().size(), live.samples().size());
  for (std::size_t k = 0; k < live.samples().size(); ++k) {
    const model::Sample& a = live.samples()[k];
    const model::Sample& b = replayed.samples()[k];
    ASSERT_EQ(a.t_us, b.t_us) << k;
    EXPECT_EQ(a.sequence, b.sequence);
    EXPECT_EQ(a.state, b.state);
    EXPECT_EQ(a.microsteps, b.microsteps);
    EXPECT_EQ(a.has_truth, b.has_truth);
    EXPECT_TRUE(same_double(a.average_n, b.average_n));
    EXPECT_TRUE(same_double(a.actual_average_n, b.actual_average_n));
    EXPECT_TRUE(same_double(a.relative_error_pct, b.relative_error_pct)) << k;
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(a.fingers[i].adc_code, b.fingers[i].adc_code);
      EXPECT_EQ(a.fingers[i].node, b.fingers[i].node);
      EXPECT_EQ(a.fingers[i].contact, b.fingers[i].contact);
      EXPECT_EQ(a.fingers[i].flags, b.fingers[i].flags);
      EXPECT_TRUE(same_float(a.fingers[i].force_n, b.fingers[i].force_n));
      EXPECT_TRUE(same_float(a.fingers[i].position_mm, b.fingers[i].position_mm));
      EXPECT_TRUE(same_float(a.fingers[i].confidence, b.fingers[i].confidence));
      EXPECT_TRUE(same_float(a.fingers[i].reference_force_n, b.fingers[i].reference_force_n));
      EXPECT_TRUE(same_float(a.fingers[i].true_force_n, b.fingers[i].true_force_n));
    }
  }
  ASSERT_EQ(replayed.log().size(), live.log().size());
  for (std::size_t k = 0; k < live.log().size(); ++k) {
    EXPECT_EQ(replayed.log()[k].text, live.log()[k].text);
    EXPECT_EQ(replayed.log()[k].t_s, live.log()[k].t_s);
  }
  // The streaming reader gives the same.
  RecordingReader reader(path);
  SessionModel streamed;
  EXPECT_EQ(replay(reader, streamed), 668u);
  EXPECT_EQ(streamed.samples().size(), live.samples().size());
  std::remove(path.c_str());
}

// Writes the good recording with line `line` (1-based) replaced by `text`.
std::string corrupt(const std::string& name, int line, const std::string& text) {
  SessionModel live;
  const std::string good = record_session(live);
  std::ifstream in(good);
  std::ostringstream out;
  std::string l;
  for (int n = 1; std::getline(in, l); ++n) out << (n == line ? text : l) << '\n';
  std::remove(good.c_str());
  const std::string path = temp_path(name);
  std::ofstream(path) << out.str();
  return path;
}

void expect_refused(const std::string& path, const std::string& expected) {
  try {
    read_recording(path);
    ADD_FAILURE() << path << " was read; expected: " << expected;
  } catch (const RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
        << "message: " << e.what() << "\nexpected to contain: " << expected;
  }
  std::remove(path.c_str());
}

// Line 10 is the first telemetry row (8 header lines, the column names).
std::string first_row() {
  SessionModel live;
  const std::string good = record_session(live);
  std::ifstream in(good);
  std::string l;
  for (int n = 1; n <= 10; ++n) std::getline(in, l);
  std::remove(good.c_str());
  return l;
}

std::string replace_cell(std::string row, int column, const std::string& value) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(row);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!row.empty() && row.back() == ',') cells.emplace_back();
  cells[static_cast<std::size_t>(column)] = value;
  std::string out;
  for (std::size_t i = 0; i < cells.size(); ++i) out += (i ? "," : "") + cells[i];
  return out;
}

TEST(CsvRecording, RefusesBadFilesNamingTheFieldAndValue) {
  const std::string row = first_row();
  const auto& cols = csv_columns();
  auto column = [&](const std::string& name) {
    return static_cast<int>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  expect_refused(corrupt("magic", 1, "time,force"),
                 ":1: line 1 = 'time,force': not a ropegrip studio recording");
  expect_refused(corrupt("version", 2, "# format_version: 7"),
                 ":2: format_version = '7': this studio reads version 1");
  expect_refused(corrupt("columns", 9, "host_time_s,kind,sequence,time_us,mode"),
                 ":9: column 5 = 'mode': expected 'state'");
  expect_refused(corrupt("force", 10, replace_cell(row, column("f1_force_n"), "abc")),
                 ":10: column f1_force_n = 'abc': expected a finite number");
  expect_refused(corrupt("nan", 10, replace_cell(row, column("f2_confidence"), "nan")),
                 ":10: column f2_confidence = 'nan': expected a finite number");
  expect_refused(corrupt("state", 10, replace_cell(row, column("state"), "9")),
                 ":10: column state = '9': expected an integer 0 … 6");
  expect_refused(corrupt("node", 10, replace_cell(row, column("f0_node"), "99999")),
                 ":10: column f0_node = '99999': expected an integer -32768 … 32767");
  expect_refused(corrupt("kind", 10, replace_cell(row, column("kind"), "telemtry")),
                 ":10: column kind = 'telemtry': expected telemetry, plant_truth or event");
  expect_refused(corrupt("short", 10, "0.0,telemetry,1"),
                 ":10: the row has 3 columns; expected 48");
  expect_refused(corrupt("seq", 10, replace_cell(row, column("sequence"), "-1")),
                 ":10: column sequence = '-1': expected an integer 0 … 65535");

  const std::string empty = temp_path("empty");
  std::ofstream(empty).close();
  expect_refused(empty, ":0: the file is empty");
  const std::string binary = temp_path("binary");
  std::ofstream(binary, std::ios::binary) << std::string("\x89PNG\r\n\x1a\n\0\0", 10);
  expect_refused(binary, "not a ropegrip studio recording");
  expect_refused("/nonexistent/dir/x.csv", "recording /nonexistent/dir/x.csv: cannot open");
}

TEST(CsvRecording, NamesAPathItCannotWrite) {
  CsvRecorder rec;
  try {
    rec.open("/nonexistent/dir/out.csv", metadata());
    ADD_FAILURE() << "opened";
  } catch (const RecordingError& e) {
    EXPECT_STREQ(e.what(),
                 "recording /nonexistent/dir/out.csv: cannot create the file for writing");
  }
  RecordingMetadata m = metadata();
  m.config = "two\nlines";
  EXPECT_THROW(rec.open(temp_path("lines"), m), RecordingError);
  EXPECT_FALSE(rec.is_open());
}

}  // namespace
}  // namespace ropegrip::studio::record
