#include "ropegrip/studio/model/session_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "ropegrip/sensing/finger_sensing.hpp"

namespace ropegrip::studio::model {
namespace p = ropegrip::protocol;

namespace {

const char* state_name(p::GripperState s) {
  switch (s) {
    case p::GripperState::kIdle:
      return "idle";
    case p::GripperState::kClosing:
      return "closing";
    case p::GripperState::kContact:
      return "contact";
    case p::GripperState::kHolding:
      return "holding";
    case p::GripperState::kOpening:
      return "opening";
    case p::GripperState::kFault:
      return "fault";
    case p::GripperState::kHoming:
      return "homing";
  }
  return "?";
}

// The firmware core's codes (include/ropegrip/firmware/core/gripper_core.hpp).
const char* fault_name(std::uint16_t code) {
  switch (code) {
    case 1:
      return "ADC code out of range";
    case 2:
      return "sensor stuck";
    case 3:
      return "bad tables";
    case 4:
      return "heartbeat lost";
    case 5:
      return "watchdog reset";
    case 6:
      return "bad parameters";
    case 7:
      return "homing failed: no open-limit switch";
    case 8:
      return "homing stopped: not homed";
    default:
      return "unknown fault";
  }
}

const char* limit_name(std::uint16_t code) {
  switch (code) {
    case 0:
      return "force limit reached";
    case 1:
      return "travel end reached before the force limit";
    case 2:
      return "force settled at the target";
    default:
      return "unknown limit";
  }
}

}  // namespace

std::string describe_event(const p::Event& event) {
  std::string text;
  switch (event.kind) {
    case p::EventKind::kContact:
      text = "contact";
      break;
    case p::EventKind::kLimit:
      text =
          std::string("limit ") + std::to_string(event.code) + " (" + limit_name(event.code) + ")";
      break;
    case p::EventKind::kFault:
      text =
          std::string("fault ") + std::to_string(event.code) + " (" + fault_name(event.code) + ")";
      break;
  }
  if (event.finger != p::kNoFinger) text += ", finger " + std::to_string(event.finger + 1);
  return text;
}

SessionModel::SessionModel(ModelOptions options) : options_(options) {}

void SessionModel::clear() {
  samples_.clear();
  log_.clear();
  counters_ = {};
  have_clock_ = false;
  last_time_us_ = 0;
  last_t_us_ = 0;
  peak_actual_n_ = 0.0;
}

void SessionModel::set_options(const ModelOptions& options) {
  options_ = options;
  trim();
  while (log_.size() > options_.max_log) log_.pop_front();
}

std::int64_t SessionModel::to_session_us(std::uint32_t time_us, bool advance) {
  if (!have_clock_) {
    if (!advance) return 0;
    have_clock_ = true;
    last_time_us_ = time_us;
    last_t_us_ = 0;
    return 0;
  }
  // Unsigned difference: the 32-bit clock's wrap (71.6 min) is a step forward.
  const std::uint32_t ahead = time_us - last_time_us_;
  std::int64_t t = last_t_us_;
  if (ahead < 0x80000000u) {
    t += ahead;
  } else if (!advance) {
    t -= static_cast<std::int64_t>(0u - ahead);  // an event slightly before the last sample
  } else {
    ++counters_.clock_restarts;  // the device reset: keep the session's time running
  }
  if (advance) {
    last_time_us_ = time_us;
    last_t_us_ = t;
  }
  return t;
}

void SessionModel::push_log(LogEntry entry) {
  log_.push_back(std::move(entry));
  while (log_.size() > options_.max_log) log_.pop_front();
}

void SessionModel::add_telemetry(const p::Telemetry& telemetry, std::uint16_t sequence) {
  Sample s;
  s.t_us = to_session_us(telemetry.time_us, true);
  s.t_s = 1e-6 * static_cast<double>(s.t_us);
  s.time_us = telemetry.time_us;
  s.sequence = sequence;
  s.state = telemetry.state;
  s.microsteps = telemetry.microsteps;
  double sum = 0.0;
  for (int i = 0; i < kFingerCount; ++i) {
    const p::FingerTelemetry& in = telemetry.fingers[static_cast<std::size_t>(i)];
    FingerSample& f = s.fingers[static_cast<std::size_t>(i)];
    f.force_n = in.force_n;
    f.position_mm = in.position_mm;
    f.confidence = in.confidence;
    f.node = in.node;
    f.adc_code = in.adc_code;
    f.contact = in.contact;
    f.flags = in.flags;
    f.object_compliance_mm_per_n = in.object_compliance_mm_per_n;
    f.object_sigma_mm_per_n = in.object_sigma_mm_per_n;
    sum += in.contact ? in.force_n : 0.0;
  }
  s.average_n = sum / kFingerCount;
  const p::GripperState previous = samples_.empty() ? s.state : samples_.back().state;
  if (counters_.telemetry == 0 || previous != s.state) {
    LogEntry e;
    e.kind = LogEntry::Kind::kState;
    e.t_s = s.t_s;
    e.from = previous;
    e.to = s.state;
    e.text = counters_.telemetry == 0
                 ? std::string("state ") + state_name(s.state)
                 : std::string(state_name(previous)) + " → " + state_name(s.state);
    push_log(std::move(e));
  }
  samples_.push_back(s);
  ++counters_.telemetry;
  trim();
}

void SessionModel::add_plant_truth(const p::PlantTruth& truth) {
  if (samples_.empty() || samples_.back().time_us != truth.time_us || samples_.back().has_truth) {
    ++counters_.unmatched_truth;
    return;
  }
  Sample& s = samples_.back();
  s.has_truth = true;
  double sum = 0.0;
  for (int i = 0; i < kFingerCount; ++i) {
    const p::FingerTruth& in = truth.fingers[static_cast<std::size_t>(i)];
    FingerSample& f = s.fingers[static_cast<std::size_t>(i)];
    f.reference_force_n = in.reference_force_n;
    f.true_force_n = in.true_force_n;
    sum += in.reference_force_n;
  }
  s.actual_average_n = sum / kFingerCount;
  peak_actual_n_ = std::max(peak_actual_n_, s.actual_average_n);
  if (s.actual_average_n > options_.error_floor_n &&
      s.actual_average_n > options_.error_threshold_of_peak * peak_actual_n_) {
    s.relative_error_pct = 100.0 * (s.average_n - s.actual_average_n) / s.actual_average_n;
  }
  ++counters_.truths;
}

void SessionModel::add_event(const p::Event& event) {
  LogEntry e;
  e.kind = LogEntry::Kind::kEvent;
  e.t_s = 1e-6 * static_cast<double>(to_session_us(event.time_us, false));
  e.event = event;
  e.text = describe_event(event);
  push_log(std::move(e));
  ++counters_.events;
}

void SessionModel::trim() {
  if (samples_.empty()) return;
  const std::int64_t oldest =
      samples_.back().t_us - static_cast<std::int64_t>(std::llround(options_.window_s * 1e6));
  while (samples_.size() > 1 &&
         (samples_.size() > options_.max_samples || samples_.front().t_us < oldest)) {
    samples_.pop_front();
    ++counters_.trimmed;
  }
}

double SessionModel::first_time_s() const {
  return samples_.empty() ? 0.0 : samples_.front().t_s;
}

double SessionModel::last_time_s() const {
  return samples_.empty() ? 0.0 : samples_.back().t_s;
}

std::size_t SessionModel::memory_bytes() const {
  std::size_t bytes = sizeof(*this) + samples_.size() * sizeof(Sample);
  for (const LogEntry& e : log_) bytes += sizeof(LogEntry) + e.text.capacity();
  return bytes;
}

std::string describe_object(const Sample& sample) {
  sensing::ObjectEstimate per_finger[kFingerCount];
  int n = 0;
  for (const FingerSample& f : sample.fingers) {
    if (!f.contact || !(f.flags & p::kFingerFlagObject)) continue;
    per_finger[n++] =
        sensing::ObjectEstimate{1, f.object_compliance_mm_per_n, f.object_sigma_mm_per_n};
  }
  const sensing::ObjectEstimate e = sensing::combine_object_estimates(per_finger, n);
  if (e.levels == 0) return "–";
  const float k = sensing::object_stiffness_n_per_mm(e);
  // The fingers' scatter and the model's error (docs/sensing.md §7).
  const float sigma = sensing::object_total_sigma_mm_per_n(e);
  char text[96];
  if (k > 0.0f) {
    std::snprintf(text, sizeof text, "%.2f N/mm ± %.0f %%", static_cast<double>(k),
                  100.0 * static_cast<double>(sigma / e.compliance_mm_per_n));
  } else {
    std::snprintf(text, sizeof text, "rigid (stiffer than %.0f N/mm)",
                  static_cast<double>(sensing::object_stiffer_than_n_per_mm(e)));
  }
  return text;
}

}  // namespace ropegrip::studio::model
