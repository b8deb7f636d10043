// The studio's data model (DESIGN.md §6): the telemetry of one session as
// per-finger series (the model method's force, contact node and position),
// the actual force where the link has one (plant_truth's reference sensor:
// the virtual gripper only), the average of the fingers against the actual
// average, its relative error (the paper's Figs. 7–9), and the state changes
// and events. Memory is bounded: only the last window_s seconds of samples
// (and at most max_samples) are kept. Qt-free; fed by the link (live) or by a
// recording (replay) through the same three calls.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <string>

#include "ropegrip/protocol/messages.hpp"

namespace ropegrip::studio::model {

inline constexpr int kFingerCount = protocol::kFingerCount;

struct ModelOptions {
  double window_s = 60.0;            // history kept, seconds of device time
  std::size_t max_samples = 200000;  // and never more samples than this
  std::size_t max_log = 2000;        // state changes and events kept
  // The relative error is shown where the actual average exceeds this
  // fraction of its peak so far (as `ropegrip experiment` scores it) and
  // error_floor_n, so that the reference sensor's noise before contact does
  // not read as −100 %.
  double error_threshold_of_peak = 0.05;
  double error_floor_n = 0.5;
};

struct FingerSample {
  float force_n = 0.0f;      // model method (or the paper's, flags bit 1)
  float position_mm = 0.0f;  // contact position from the tip
  float confidence = 0.0f;
  std::int16_t node = 0;  // 10 … 16, 0 = no contact
  std::uint16_t adc_code = 0;
  std::uint8_t contact = 0;
  std::uint8_t flags = 0;
  // The object's give per newton and its standard error (flags bit 3).
  float object_compliance_mm_per_n = 0.0f;
  float object_sigma_mm_per_n = 0.0f;
  // From plant_truth (NaN without one).
  float reference_force_n = std::numeric_limits<float>::quiet_NaN();
  float true_force_n = std::numeric_limits<float>::quiet_NaN();
};

struct Sample {
  double t_s = 0.0;           // since the session's first telemetry, device clock
  std::int64_t t_us = 0;      // the same, µs (exact)
  std::uint32_t time_us = 0;  // as sent
  std::uint16_t sequence = 0;
  protocol::GripperState state = protocol::GripperState::kIdle;
  std::int32_t microsteps = 0;
  std::array<FingerSample, kFingerCount> fingers{};
  bool has_truth = false;
  double average_n = 0.0;  // mean force of the three fingers (0 without contact)
  // Mean reference force, NaN without plant_truth.
  double actual_average_n = std::numeric_limits<double>::quiet_NaN();
  // 100 (average − actual) / actual, NaN where not scored.
  double relative_error_pct = std::numeric_limits<double>::quiet_NaN();
};

struct LogEntry {
  enum class Kind { kState, kEvent };
  Kind kind = Kind::kState;
  double t_s = 0.0;
  protocol::GripperState from = protocol::GripperState::kIdle, to = protocol::GripperState::kIdle;
  protocol::Event event{};
  std::string text;  // "closing → contact", "contact, finger 2", "fault 4 (heartbeat lost)"
};

struct ModelCounters {
  std::uint64_t telemetry = 0;        // samples added in the session
  std::uint64_t truths = 0;           // plant_truth frames attached to their sample
  std::uint64_t unmatched_truth = 0;  // plant_truth without the telemetry of its time
  std::uint64_t events = 0;
  std::uint64_t trimmed = 0;         // samples dropped off the window's end
  std::uint64_t clock_restarts = 0;  // device time went backwards (the device reset)
};

std::string describe_event(const protocol::Event& event);

// The object's stiffness as the fingers in contact estimate it (their
// compliances combined, docs/sensing.md §7): "5.12 N/mm ± 4 %", "rigid
// (stiffer than 180 N/mm)", or "–" while no finger has an estimate.
std::string describe_object(const Sample& sample);

class SessionModel {
 public:
  explicit SessionModel(ModelOptions options = {});

  void add_telemetry(const protocol::Telemetry& telemetry, std::uint16_t sequence = 0);
  // Attached to the latest sample when its time_us matches (the SIL sends it
  // right after the telemetry it belongs to).
  void add_plant_truth(const protocol::PlantTruth& truth);
  void add_event(const protocol::Event& event);
  void clear();                                   // a new session
  void set_options(const ModelOptions& options);  // trims at once if the window shrank

  const ModelOptions& options() const { return options_; }
  const std::deque<Sample>& samples() const { return samples_; }
  const std::deque<LogEntry>& log() const { return log_; }
  const ModelCounters& counters() const { return counters_; }
  // Any plant_truth seen: the link has an actual force.
  bool has_actual() const { return counters_.truths > 0; }
  bool empty() const { return samples_.empty(); }
  double first_time_s() const;
  double last_time_s() const;
  // Bytes held by the samples and the log (for the status bar and the benchmark).
  std::size_t memory_bytes() const;

 private:
  std::int64_t to_session_us(std::uint32_t time_us, bool advance);
  void push_log(LogEntry entry);
  void trim();

  ModelOptions options_;
  std::deque<Sample> samples_;
  std::deque<LogEntry> log_;
  ModelCounters counters_;
  bool have_clock_ = false;
  std::uint32_t last_time_us_ = 0;
  std::int64_t last_t_us_ = 0;
  double peak_actual_n_ = 0.0;
};

}  // namespace ropegrip::studio::model
