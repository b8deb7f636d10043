// Recording of a session to CSV (docs/studio.md): every telemetry,
// plant_truth and event frame as it came from the link, one row each, with
// the host's time and the frame's sequence number, under a header of the
// run's metadata (config, source, firmware and protocol versions, date).
// A recording is read back row by row (RecordingReader) and replayed into
// the same data model the live link feeds. Qt-free.
#pragma once

#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "ropegrip/protocol/messages.hpp"
#include "ropegrip/studio/model/session_model.hpp"

namespace ropegrip::studio::record {

inline constexpr int kFormatVersion = 1;
inline constexpr char kMagicLine[] = "# ropegrip studio recording";

struct RecordingMetadata {
  std::string date;              // ISO 8601, UTC, when the recording started
  std::string source;            // "serial /dev/ttyUSB0 @ 921600 baud", "virtual gripper: …"
  std::string config;            // the gripper config (path or preset), or who holds it
  std::string firmware_version;  // from the device's hello
  int protocol_version = protocol::kProtocolVersion;
  std::uint32_t capabilities = 0;
};

// Bad input: the message names the file, the line, the column and the value.
class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The CSV's column names, in order.
const std::vector<std::string>& csv_columns();

class CsvRecorder {
 public:
  CsvRecorder() = default;
  CsvRecorder(const CsvRecorder&) = delete;
  CsvRecorder& operator=(const CsvRecorder&) = delete;
  ~CsvRecorder();

  // Creates (truncates) `path` and writes the header. Throws RecordingError
  // naming the path if it cannot be written or a metadata field holds a line break.
  void open(const std::string& path, const RecordingMetadata& metadata);
  bool is_open() const { return out_.is_open(); }
  const std::string& path() const { return path_; }
  std::uint64_t rows() const { return rows_; }

  // host_time_s: seconds since the recording started, on the host's clock.
  void write_telemetry(double host_time_s, std::uint16_t sequence, const protocol::Telemetry& t);
  void write_truth(double host_time_s, std::uint16_t sequence, const protocol::PlantTruth& t);
  void write_event(double host_time_s, std::uint16_t sequence, const protocol::Event& e);
  // Flushes and closes; throws RecordingError if any write failed (disk full).
  void close();

 private:
  void check_stream(const char* what);
  void finish_row(const std::string& row);  // writes it, counts it, checks the stream
  std::ofstream out_;
  std::string path_;
  std::uint64_t rows_ = 0;
};

struct RecordedFrame {
  enum class Kind { kTelemetry, kPlantTruth, kEvent };
  Kind kind = Kind::kTelemetry;
  double host_time_s = 0.0;
  std::uint16_t sequence = 0;
  protocol::Telemetry telemetry;  // kind kTelemetry
  protocol::PlantTruth truth;     // kind kPlantTruth
  protocol::Event event;          // kind kEvent
};

// Streams a recording: the header at open, then one frame per next(). Bad
// input throws RecordingError ("rec.csv:14: column f1_force_n = 'x': expected
// a finite number"); the reader never crashes on a wrong file.
class RecordingReader {
 public:
  explicit RecordingReader(const std::string& path);
  const RecordingMetadata& metadata() const { return metadata_; }
  // The next frame into *out; false at the end of the file.
  bool next(RecordedFrame* out);
  int line() const { return line_; }

 private:
  [[noreturn]] void fail(const std::string& what) const;
  std::ifstream in_;
  std::string path_;
  RecordingMetadata metadata_;
  int line_ = 0;
};

struct Recording {
  RecordingMetadata metadata;
  std::vector<RecordedFrame> frames;
};
// The whole file in memory (tests, short recordings).
Recording read_recording(const std::string& path);

// Feeds the frames to the model as the live link does; returns the count.
std::uint64_t replay(RecordingReader& reader, model::SessionModel& model);
std::uint64_t replay(const Recording& recording, model::SessionModel& model);
void replay_frame(const RecordedFrame& frame, model::SessionModel& model);

}  // namespace ropegrip::studio::record
