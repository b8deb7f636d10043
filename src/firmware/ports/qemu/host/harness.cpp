#include "ropegrip/firmware/ports/qemu/harness.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "ropegrip/firmware/core/params.hpp"

namespace ropegrip::firmware::qemu::harness {

Clock::time_point deadline_in(Clock::time_point hard, int step_ms) {
  return std::min(hard, Clock::now() + std::chrono::milliseconds(step_ms));
}

namespace {

// Fixed-point and general formats, `digits` after the point / significant.
std::string fixed(double a, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, a);
  return buf;
}
std::string general(double a, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, a);
  return buf;
}

// Encodes the host's frames with one sequence counter per run.
class HostFrames {
 public:
  template <class M>
  std::uint16_t append(const M& m, std::vector<std::uint8_t>* out) {
    std::uint8_t frame[p::kMaxFrameBytes];
    const p::EncodeResult r = p::encode_message(m, sequence_, frame, sizeof frame);
    if (r.status != p::Status::kOk) throw HarnessError("the host could not encode a frame");
    out->insert(out->end(), frame, frame + r.size);
    return sequence_++;
  }

 private:
  std::uint16_t sequence_ = 0;
};

const char* state_name(p::GripperState s) {
  return core::to_string(static_cast<core::State>(s));
}

}  // namespace

// ---------------------------------------------------------------- plant

void Plant::read_adc(std::uint16_t (&codes)[core::kFingerCount]) {
  std::uint16_t fresh[core::kFingerCount];
  sil::TwinHal::read_adc(fresh);  // the twin goes on either way
  for (int i = 0; i < core::kFingerCount; ++i) {
    if (!frozen_) last_[i] = fresh[i];
    codes[i] = last_[i];
  }
}

// ---------------------------------------------------------------- frames

bool absorb(const p::Frame& frame, TickLog* tick) {
  tick->last_sequence = frame.header.sequence;
  switch (frame.header.type) {
    case p::MessageType::kTelemetry:
      if (p::decode_message(frame, &tick->telemetry) != p::Status::kOk) return false;
      tick->has_telemetry = true;
      return true;
    case p::MessageType::kEvent: {
      p::Event e;
      if (p::decode_message(frame, &e) != p::Status::kOk) return false;
      tick->events.push_back(e);
      return true;
    }
    case p::MessageType::kAck: {
      p::Ack a;
      if (p::decode_message(frame, &a) != p::Status::kOk) return false;
      tick->acks.push_back(a);
      return true;
    }
    case p::MessageType::kNack: {
      p::Nack n;
      if (p::decode_message(frame, &n) != p::Status::kOk) return false;
      tick->nacks.push_back(n);
      return true;
    }
    case p::MessageType::kParamValue: {
      p::ParamValue v;
      if (p::decode_message(frame, &v) != p::Status::kOk) return false;
      tick->params.push_back(v);
      return true;
    }
    default:
      return false;
  }
}

// ---------------------------------------------------------------- HIL device

void HilDevice::receive(const std::function<bool(const p::Frame&)>& on_frame,
                        Clock::time_point deadline, const std::string& what) {
  while (true) {
    while (backlog_at_ < backlog_.size()) {
      if (decoder_.push(backlog_[backlog_at_++]) == p::Status::kFrame && on_frame(decoder_.frame()))
        return;
    }
    backlog_.clear();
    backlog_at_ = 0;
    stream_.read_some(&backlog_, deadline, what);
  }
}

void HilDevice::open(Clock::time_point deadline) {
  receive(
      [&](const p::Frame& f) {
        if (f.header.type != p::MessageType::kHello) return false;
        if (p::decode_message(f, &banner_) != p::Status::kOk)
          throw HarnessError(std::string(name_) + ": its banner hello does not decode");
        return true;
      },
      deadline, "the firmware's banner (an unsolicited hello)");
}

void HilDevice::request(const std::vector<std::uint8_t>& bytes,
                        const std::function<bool(const p::Frame&)>& is_answer,
                        Clock::time_point deadline, const std::string& what) {
  stream_.write(bytes.data(), bytes.size());
  receive(is_answer, deadline, what);
}

void HilDevice::host_write(const std::vector<std::uint8_t>& bytes) {
  pending_.insert(pending_.end(), bytes.begin(), bytes.end());
}

void HilDevice::run_tick(Plant& plant, TickLog* tick, Clock::time_point deadline) {
  if (!plant_started_) {
    // The firmware's HAL gates the steps by its driver enable; the plant
    // takes every step position it reports.
    plant.set_motor_enabled(true);
    plant_started_ = true;
  }
  std::uint16_t codes[core::kFingerCount];
  plant.read_adc(codes);
  p::HilSensorSample sample;
  sample.time_us = plant.now_us();
  for (int i = 0; i < core::kFingerCount; ++i)
    sample.adc_codes[static_cast<std::size_t>(i)] = codes[i];
  sample.switches = plant.open_limit_active() ? p::kSwitchOpenLimit : 0;
  std::uint8_t frame[p::kMaxFrameBytes];
  const p::EncodeResult r = p::encode_message(sample, tx_sequence_++, frame, sizeof frame);
  if (r.status != p::Status::kOk) throw HarnessError("the plant could not encode a sample");
  pending_.insert(pending_.end(), frame, frame + r.size);
  stream_.write(pending_.data(), pending_.size());  // host frames first, then the sample
  pending_.clear();
  tick->time_us = sample.time_us;
  receive(
      [&](const p::Frame& f) {
        if (f.header.type == p::MessageType::kHilStepPosition) {
          p::HilStepPosition step;
          if (p::decode_message(f, &step) != p::Status::kOk)
            throw HarnessError(std::string(name_) + ": a hil_step_position that does not decode");
          if (step.time_us != sample.time_us)
            throw HarnessError(std::string(name_) +
                               ": hil_step_position for t = " + std::to_string(step.time_us) +
                               " µs answered the sample of t = " + std::to_string(sample.time_us) +
                               " µs (lock-step broken)");
          plant.command_position(step.microsteps);
          return true;
        }
        if (!absorb(f, tick))
          throw HarnessError(std::string(name_) + ": unexpected frame type " +
                             std::to_string(static_cast<unsigned>(f.header.type)) +
                             " at t = " + std::to_string(sample.time_us) + " µs");
        return false;
      },
      deadline, "the hil_step_position of t = " + std::to_string(sample.time_us) + " µs");
  tick->plant_microsteps = plant.plant_microsteps();
}

// ---------------------------------------------------------------- memory port

bool MemoryPort::read_byte(std::uint8_t* out) {
  if (in_.empty()) return false;
  *out = in_.front();
  in_.pop_front();
  return true;
}

void MemoryPort::write(const std::uint8_t* data, std::size_t size) {
  out_.insert(out_.end(), data, data + size);
}

void MemoryPort::push_input(const std::vector<std::uint8_t>& bytes) {
  in_.insert(in_.end(), bytes.begin(), bytes.end());
}

std::vector<std::uint8_t> MemoryPort::take_output() {
  std::vector<std::uint8_t> out;
  out.swap(out_);
  return out;
}

// ---------------------------------------------------------------- SIL device

SilDevice::SilDevice(Plant& plant, const sensing::SensingTables& tables,
                     const core::CoreParams& params)
    : tables_(tables), core_(plant, params), link_(core_, port_, kDefaultTelemetryEvery) {}

void SilDevice::drain(const std::function<void(const p::Frame&)>& on_frame) {
  for (const std::uint8_t b : port_.take_output())
    if (decoder_.push(b) == p::Status::kFrame) on_frame(decoder_.frame());
}

void SilDevice::request(const std::vector<std::uint8_t>& bytes,
                        const std::function<bool(const p::Frame&)>& is_answer, Clock::time_point,
                        const std::string& what) {
  port_.push_input(bytes);
  link_.poll(1 << 20);
  bool answered = false;
  drain([&](const p::Frame& f) {
    if (!answered) answered = is_answer(f);
  });
  if (!answered) throw HarnessError("SIL: no answer to " + what);
}

void SilDevice::host_write(const std::vector<std::uint8_t>& bytes) {
  port_.push_input(bytes);
  link_.poll(1 << 20);  // now, at this tick's time, as the HIL port does before the next sample
}

void SilDevice::run_tick(Plant& plant, TickLog* tick, Clock::time_point) {
  if (!booted_) {
    core_.boot(tables_);
    booted_ = true;
  }
  core_.tick();
  link_.after_tick(plant.now_us());
  tick->time_us = plant.now_us();
  drain([&](const p::Frame& f) {
    if (!absorb(f, tick))
      throw HarnessError("SIL: unexpected frame type " +
                         std::to_string(static_cast<unsigned>(f.header.type)));
  });
  tick->plant_microsteps = plant.plant_microsteps();
}

// ---------------------------------------------------------------- in-process HIL

InProcessHil::InProcessHil(const sensing::SensingTables& tables, const core::CoreParams& params)
    : firmware_(std::make_unique<HilFirmware>(port_, tables, params)) {
  firmware_->send_banner();
}

void InProcessHil::write(const std::uint8_t* data, std::size_t size) {
  port_.push_input(std::vector<std::uint8_t>(data, data + size));
  while (!port_.input_empty()) firmware_->poll(1 << 20);
}

void InProcessHil::read_some(std::vector<std::uint8_t>* out, Clock::time_point,
                             const std::string& what) {
  std::vector<std::uint8_t> bytes = port_.take_output();
  if (bytes.empty())
    throw HarnessError("in-process firmware: nothing sent while waiting for " + what);
  out->insert(out->end(), bytes.begin(), bytes.end());
}

// ---------------------------------------------------------------- the case

const char* to_string(CaseKind kind) {
  switch (kind) {
    case CaseKind::kGrasp:
      return "grasp";
    case CaseKind::kStuckSensor:
      return "stuck-sensor";
    case CaseKind::kLostLink:
      return "lost-link";
  }
  return "?";
}

namespace {

// The host's side of a case: what to send after each tick.
class Script {
 public:
  Script(const CaseSpec& spec, HostFrames& host) : spec_(spec), host_(host) {}

  void after_tick(std::int64_t k, const TickLog& t, RunLog* log, std::vector<std::uint8_t>* out) {
    if (t.has_telemetry) state_ = t.telemetry.state;
    for (const p::Event& e : t.events)
      if (e.kind == p::EventKind::kFault && fault_tick_ < 0) fault_tick_ = k;
    switch (phase_) {
      case Phase::kWaitIdle:
        if (t.has_telemetry && state_ == p::GripperState::kIdle) {
          if (spec_.kind == CaseKind::kLostLink) {
            p::SetParam sp;
            sp.param_id = static_cast<std::uint16_t>(core::ParamId::kHeartbeatTimeoutMs);
            sp.value = static_cast<float>(spec_.lost_link_timeout_ms);
            host_.append(sp, out);
          }
          p::StartGrasp start;
          start.mode = p::GraspMode::kToForceLimit;
          start.force_limit_n = spec_.force_limit_n;
          log->start_sequence = host_.append(start, out);
          log->start_tick = k;
          start_microsteps_ = t.telemetry.microsteps;
          last_beat_ = k;
          phase_ = Phase::kRunning;
        }
        break;
      case Phase::kRunning:
        if (!silent_ && k - last_beat_ >= beat_every()) {
          p::Ack beat;  // any valid frame is a heartbeat; the firmware answers no ack
          beat.acked_sequence = t.last_sequence;
          host_.append(beat, out);
          last_beat_ = k;
        }
        if (spec_.kind == CaseKind::kGrasp) {
          if (state_ == p::GripperState::kHolding) ++held_;
          if (held_ >= spec_.hold_ticks || fault_tick_ >= 0) done_ = true;
        } else {
          // The fault comes while the drive closes: from here on the codes
          // stay put (stuck sensor) or the host says nothing (lost link).
          if (log->freeze_tick < 0 && t.has_telemetry && state_ == p::GripperState::kClosing &&
              t.telemetry.microsteps - start_microsteps_ >= spec_.freeze_after_moved_microsteps) {
            log->freeze_tick = k;
            if (spec_.kind == CaseKind::kStuckSensor) frozen_ = true;
            if (spec_.kind == CaseKind::kLostLink) silent_ = true;
          }
          if (fault_tick_ >= 0 && k - fault_tick_ >= spec_.after_fault_ticks) done_ = true;
        }
        break;
    }
  }
  bool done() const { return done_; }
  bool frozen() const { return frozen_; }

 private:
  // Heartbeats well inside the timeout the case runs with.
  std::int64_t beat_every() const {
    if (spec_.kind != CaseKind::kLostLink) return spec_.heartbeat_every_ticks;
    return std::max<std::int64_t>(
        1, std::min<std::int64_t>(spec_.heartbeat_every_ticks, spec_.lost_link_timeout_ms / 4));
  }

  enum class Phase { kWaitIdle, kRunning };
  const CaseSpec& spec_;
  HostFrames& host_;
  Phase phase_ = Phase::kWaitIdle;
  p::GripperState state_ = p::GripperState::kIdle;
  std::int64_t fault_tick_ = -1;
  std::int64_t last_beat_ = 0;
  std::int32_t start_microsteps_ = 0;
  int held_ = 0;
  bool frozen_ = false;
  bool silent_ = false;
  bool done_ = false;
};

bool close_enough(float device, float expected) {
  return std::fabs(device - expected) <= 1e-6f * std::max(1.0f, std::fabs(expected));
}

}  // namespace

RunLog run_case(LockStepDevice& device, Plant& plant, const CaseSpec& spec,
                const ExpectedParams& expected, Clock::time_point hard_deadline) {
  constexpr int kStepMs = 30000;  // the longest a single answer may take
  RunLog log;
  log.device = device.name();
  log.kind = spec.kind;
  const Clock::time_point t0 = Clock::now();
  device.open(deadline_in(hard_deadline, kStepMs));
  HostFrames host;

  std::vector<std::uint8_t> bytes;
  host.append(p::Hello{}, &bytes);
  device.request(
      bytes,
      [&](const p::Frame& f) {
        return f.header.type == p::MessageType::kHello &&
               p::decode_message(f, &log.hello) == p::Status::kOk;
      },
      deadline_in(hard_deadline, kStepMs), "the answer to hello");
  if (log.hello.protocol_version != p::kProtocolVersion)
    log.failures.push_back(log.device + ": hello: protocol version " +
                           std::to_string(log.hello.protocol_version) + ", expected " +
                           std::to_string(p::kProtocolVersion));

  // One telemetry frame per tick (the link's parameter), then the check that
  // the device runs on the config's drive and timing.
  const auto param_request = [&](const auto& message, std::uint16_t id, float* value) {
    bytes.clear();
    const std::uint16_t seq = host.append(message, &bytes);
    bool ok = false;
    device.request(
        bytes,
        [&](const p::Frame& f) {
          p::ParamValue v;
          p::Nack n;
          if (p::decode_message(f, &v) == p::Status::kOk && v.param_id == id) {
            *value = v.value;
            ok = true;
            return true;
          }
          return p::decode_message(f, &n) == p::Status::kOk && n.nacked_sequence == seq;
        },
        deadline_in(hard_deadline, kStepMs), "parameter " + std::to_string(id));
    return ok;
  };
  float value = 0.0f;
  const auto telemetry_id = static_cast<std::uint16_t>(core::ParamId::kTelemetryEveryTicks);
  if (!param_request(p::SetParam{telemetry_id, 1.0f}, telemetry_id, &value) || value != 1.0f)
    log.failures.push_back(log.device + ": set_param telemetry_every_ticks = 1 was refused");
  const struct {
    core::ParamId id;
    float want;
  } checks[] = {
      {core::ParamId::kMaxSpeedStepsPerS, expected.core.max_speed_steps_per_s},
      {core::ParamId::kAccelerationStepsPerS2, expected.core.acceleration_steps_per_s2},
      {core::ParamId::kMaxTravelMicrosteps,
       static_cast<float>(expected.core.max_travel_microsteps)},
      {core::ParamId::kStuckTicks, static_cast<float>(expected.core.stuck_ticks)},
      {core::ParamId::kHeartbeatTimeoutMs, static_cast<float>(expected.core.heartbeat_timeout_ms)},
      {core::ParamId::kHomingSpeedStepsPerS, expected.core.homing_speed_steps_per_s},
      {core::ParamId::kControlPeriodS, expected.core.control_period_s},
  };
  for (const auto& c : checks) {
    const auto id = static_cast<std::uint16_t>(c.id);
    const core::ParamInfo* info = core::find_param(id);
    if (!param_request(p::GetParam{id}, id, &value)) {
      log.failures.push_back(log.device + ": get_param " + info->name + " was refused");
    } else if (!close_enough(value, c.want)) {
      log.failures.push_back(log.device + ": parameter " + info->name + ": the device has " +
                             general(value, 9) + ", the config gives " + general(c.want, 9) + " (" +
                             info->unit + ")");
    }
  }
  if (!log.failures.empty()) {
    log.counters = device.counters();
    return log;
  }

  Script script(spec, host);
  for (std::int64_t k = 0; k < spec.max_ticks; ++k) {
    TickLog t;
    device.run_tick(plant, &t, deadline_in(hard_deadline, kStepMs));
    bytes.clear();
    script.after_tick(k, t, &log, &bytes);
    if (!bytes.empty()) {
      t.host_sent = true;
      log.last_host_tick = k;
      device.host_write(bytes);
    }
    log.ticks.push_back(std::move(t));
    plant.set_frozen(script.frozen());
    plant.advance_clock();
    if (script.done()) break;
  }
  log.counters = device.counters();
  log.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return log;
}

// ---------------------------------------------------------------- checks

namespace {

std::int64_t first_event(const RunLog& log, p::EventKind kind, std::int64_t from = 0) {
  for (std::size_t k = static_cast<std::size_t>(std::max<std::int64_t>(from, 0));
       k < log.ticks.size(); ++k)
    for (const p::Event& e : log.ticks[k].events)
      if (e.kind == kind) return static_cast<std::int64_t>(k);
  return -1;
}

// The first event of `kind` in tick k (k must hold one: from first_event).
p::Event event_at(const RunLog& log, std::int64_t k, p::EventKind kind) {
  for (const p::Event& e : log.ticks[static_cast<std::size_t>(k)].events)
    if (e.kind == kind) return e;
  return p::Event{};
}

// From the fault on: the drive still and the state fault, on the wire.
void check_safe_state(const RunLog& log, std::int64_t fault_tick, std::vector<std::string>* f) {
  const long at = log.ticks[static_cast<std::size_t>(fault_tick)].plant_microsteps;
  bool still = true;
  bool fault_state = false;
  for (std::size_t k = static_cast<std::size_t>(fault_tick); k < log.ticks.size(); ++k) {
    const TickLog& t = log.ticks[k];
    if (t.plant_microsteps != at) still = false;
    if (t.has_telemetry && t.telemetry.state == p::GripperState::kFault) fault_state = true;
    if (k > static_cast<std::size_t>(fault_tick) && t.has_telemetry &&
        t.telemetry.state != p::GripperState::kFault)
      f->push_back("telemetry left the fault state at t = " + std::to_string(t.time_us) + " µs");
  }
  if (!fault_state) f->push_back("no telemetry frame with state fault after the fault event");
  if (!still)
    f->push_back("the drive moved after the fault (from " + std::to_string(at) + " microsteps)");
  if (log.ticks.size() - static_cast<std::size_t>(fault_tick) < 10)
    f->push_back("the run ended less than 10 ticks after the fault");
}

}  // namespace

void check_case(const CaseSpec& spec, RunLog* log) {
  std::vector<std::string>& f = log->failures;
  const std::string who = log->device + " " + to_string(spec.kind) + ": ";
  const std::size_t before = f.size();
  if (log->ticks.empty()) {
    f.push_back("no tick ran");
    return;
  }
  if (log->counters.errors() != 0 || log->counters.dropped_frames != 0)
    f.push_back(std::to_string(log->counters.errors()) + " frame errors and " +
                std::to_string(log->counters.dropped_frames) + " dropped frames from the device");
  for (std::size_t k = 0; k < log->ticks.size(); ++k) {
    const TickLog& t = log->ticks[k];
    if (!t.has_telemetry) {
      f.push_back("no telemetry at t = " + std::to_string(t.time_us) + " µs");
      break;
    }
    if (t.telemetry.time_us != t.time_us) {
      f.push_back("telemetry stamped " + std::to_string(t.telemetry.time_us) +
                  " µs in the tick of " + std::to_string(t.time_us) + " µs");
      break;
    }
  }
  if (log->start_tick < 0) {
    f.push_back("the gripper never became idle (homing), so no grasp was started");
  } else {
    bool acked = false;
    const std::size_t next = static_cast<std::size_t>(log->start_tick) + 1;
    if (next < log->ticks.size())
      for (const p::Ack& a : log->ticks[next].acks)
        acked = acked || a.acked_sequence == log->start_sequence;
    if (!acked) f.push_back("start_grasp was not acked in the next tick");
  }
  const std::int64_t fault = first_event(*log, p::EventKind::kFault);
  const TickLog& last = log->ticks.back();
  switch (spec.kind) {
    case CaseKind::kGrasp: {
      const std::int64_t contact = first_event(*log, p::EventKind::kContact);
      const std::int64_t limit = first_event(*log, p::EventKind::kLimit);
      if (contact < 0) f.push_back("no contact event");
      if (limit < 0) {
        f.push_back("no limit event");
      } else if (event_at(*log, limit, p::EventKind::kLimit).code !=
                 static_cast<std::uint16_t>(core::LimitCode::kForceLimit)) {
        f.push_back("the limit event is not the force limit (code " +
                    std::to_string(event_at(*log, limit, p::EventKind::kLimit).code) + ")");
      }
      if (contact >= 0 && limit >= 0 && limit < contact)
        f.push_back("the limit came before contact");
      if (fault >= 0)
        f.push_back("fault event code " +
                    std::to_string(event_at(*log, fault, p::EventKind::kFault).code));
      if (last.telemetry.state != p::GripperState::kHolding) {
        f.push_back(std::string("ended in state ") + state_name(last.telemetry.state) +
                    ", expected holding");
      } else {
        double sum = 0.0;
        int n = 0;
        for (const p::FingerTelemetry& ft : last.telemetry.fingers)
          if (ft.contact) {
            sum += ft.force_n;
            ++n;
          }
        if (n == 0 || sum / n < spec.force_limit_n)
          f.push_back("held with a mean estimated force of " + fixed(n ? sum / n : 0.0, 3) +
                      " N, below the " + fixed(spec.force_limit_n, 1) + " N limit");
      }
      break;
    }
    case CaseKind::kStuckSensor:
    case CaseKind::kLostLink: {
      const bool stuck = spec.kind == CaseKind::kStuckSensor;
      const auto want = stuck ? core::FaultCode::kSensorStuck : core::FaultCode::kHeartbeatLost;
      if (log->freeze_tick < 0)
        f.push_back(std::string("the drive never closed far enough to ") +
                    (stuck ? "freeze the codes" : "cut the link"));
      if (fault >= 0 && log->freeze_tick >= 0 && fault <= log->freeze_tick)
        f.push_back("the fault came before the codes froze or the link went quiet");
      if (fault < 0) {
        f.push_back(std::string("no fault event (expected ") + core::to_string(want) + ")");
        break;
      }
      const p::Event e = event_at(*log, fault, p::EventKind::kFault);
      if (e.code != static_cast<std::uint16_t>(want))
        f.push_back("fault event code " + std::to_string(e.code) + " (" +
                    core::to_string(static_cast<core::FaultCode>(e.code)) + "), expected " +
                    std::to_string(static_cast<unsigned>(want)) + " (" + core::to_string(want) +
                    ")");
      check_safe_state(*log, fault, &f);
      if (stuck && log->freeze_tick >= 0) {
        // The codes of freeze_tick repeat from the next tick on: the
        // stuck_ticks-th equal reading (drive moving) is the fault.
        const std::int64_t after = fault - log->freeze_tick;
        const std::int64_t want_ticks = core::CoreParams{}.stuck_ticks;
        if (after < want_ticks - 2 || after > want_ticks + 3)
          f.push_back("stuck fault " + std::to_string(after) +
                      " ticks after the freeze, expected " + std::to_string(want_ticks));
        const TickLog& t = log->ticks[static_cast<std::size_t>(fault)];
        if (t.has_telemetry && (t.telemetry.fingers[e.finger < 3 ? e.finger : 0].flags &
                                p::kFingerFlagSensorFault) == 0)
          f.push_back("the stuck finger's telemetry has no sensor-fault flag");
      }
      if (!stuck) {
        const std::int64_t after = fault - log->last_host_tick;
        const auto want_ticks = static_cast<std::int64_t>(spec.lost_link_timeout_ms) + 1;
        if (after < want_ticks - 1 || after > want_ticks + 2)
          f.push_back("link-lost fault " + std::to_string(after) +
                      " ticks after the host's last frame, expected " + std::to_string(want_ticks));
      }
      break;
    }
  }
  for (std::size_t i = before; i < f.size(); ++i) f[i] = who + f[i];
}

// ---------------------------------------------------------------- comparison

namespace {

struct TimedEvent {
  std::int64_t tick;
  p::Event event;
};

std::vector<TimedEvent> events_of(const RunLog& log) {
  std::vector<TimedEvent> out;
  for (std::size_t k = 0; k < log.ticks.size(); ++k)
    for (const p::Event& e : log.ticks[k].events) out.push_back({static_cast<std::int64_t>(k), e});
  return out;
}

const char* kind_name(p::EventKind kind) {
  switch (kind) {
    case p::EventKind::kContact:
      return "contact";
    case p::EventKind::kLimit:
      return "limit";
    case p::EventKind::kFault:
      return "fault";
  }
  return "?";
}

std::string event_text(const p::Event& e) {
  std::string s = kind_name(e.kind);
  if (e.finger != p::kNoFinger) s += " finger " + std::to_string(e.finger);
  if (e.kind == p::EventKind::kFault)
    s += std::string(" ") + core::to_string(static_cast<core::FaultCode>(e.code));
  if (e.kind == p::EventKind::kLimit)
    s += e.code == static_cast<std::uint16_t>(core::LimitCode::kForceLimit) ? " force"
                                                                            : " travel end";
  return s;
}

}  // namespace

std::string describe_events(const RunLog& log) {
  std::string s;
  for (const TimedEvent& t : events_of(log)) {
    if (!s.empty()) s += ", ";
    s += event_text(t.event) + " @ " + fixed(t.event.time_us * 1e-6, 3) + " s";
  }
  return s.empty() ? "none" : s;
}

std::string describe_final(const RunLog& log) {
  if (log.ticks.empty()) return "no ticks";
  const TickLog& t = log.ticks.back();
  std::string s = std::string(state_name(t.telemetry.state)) + " at " +
                  std::to_string(t.telemetry.microsteps) +
                  " microsteps, t = " + fixed(t.time_us * 1e-6, 3) + " s; forces";
  for (const p::FingerTelemetry& f : t.telemetry.fingers) s += " " + fixed(f.force_n, 3);
  return s + " N";
}

Comparison compare_runs(const RunLog& a, const RunLog& b, const Tolerances& tol) {
  Comparison c;
  const std::string pair = a.device + " vs " + b.device + " (" + to_string(a.kind) + "): ";
  const std::vector<TimedEvent> ea = events_of(a), eb = events_of(b);
  c.same_events = ea.size() == eb.size();
  for (std::size_t i = 0; c.same_events && i < ea.size(); ++i) {
    const p::Event &x = ea[i].event, &y = eb[i].event;
    if (x.kind != y.kind || x.finger != y.finger || x.code != y.code) {
      c.same_events = false;
      break;
    }
    c.max_event_shift_ticks =
        std::max(c.max_event_shift_ticks, static_cast<int>(std::llabs(ea[i].tick - eb[i].tick)));
  }
  if (!c.same_events)
    c.failures.push_back(pair + "the events differ: " + describe_events(a) + " | " +
                         describe_events(b));
  else if (c.max_event_shift_ticks > tol.event_ticks)
    c.failures.push_back(pair + "events up to " + std::to_string(c.max_event_shift_ticks) +
                         " ticks apart (tolerance " + std::to_string(tol.event_ticks) + ")");

  c.ticks_compared = std::min(a.ticks.size(), b.ticks.size());
  for (std::size_t k = 0; k < c.ticks_compared; ++k) {
    const TickLog &x = a.ticks[k], &y = b.ticks[k];
    if (!x.has_telemetry || !y.has_telemetry) continue;
    if (x.telemetry.state != y.telemetry.state) ++c.state_mismatches;
    for (int i = 0; i < p::kFingerCount; ++i) {
      const auto fi = static_cast<std::size_t>(i);
      const double d = std::fabs(static_cast<double>(x.telemetry.fingers[fi].force_n) -
                                 y.telemetry.fingers[fi].force_n);
      if (d > c.max_force_diff_n) {
        c.max_force_diff_n = d;
        c.max_force_diff_tick = static_cast<std::int64_t>(k);
      }
    }
    c.max_microsteps_diff =
        std::max(c.max_microsteps_diff, std::labs(x.plant_microsteps - y.plant_microsteps));
  }
  if (c.max_force_diff_n > tol.force_n)
    c.failures.push_back(
        pair + "force estimates differ by up to " + general(c.max_force_diff_n, 4) + " N (t = " +
        fixed(a.ticks[static_cast<std::size_t>(c.max_force_diff_tick)].time_us * 1e-6, 3) +
        " s; tolerance " + general(tol.force_n, 3) + " N)");
  if (c.state_mismatches > tol.state_mismatch_ticks)
    c.failures.push_back(pair + std::to_string(c.state_mismatches) +
                         " ticks in different states (tolerance " +
                         std::to_string(tol.state_mismatch_ticks) + ")");
  if (c.max_microsteps_diff > tol.microsteps)
    c.failures.push_back(pair + "drive positions differ by up to " +
                         std::to_string(c.max_microsteps_diff) + " microsteps (tolerance " +
                         std::to_string(tol.microsteps) + ")");
  const long length_diff =
      std::labs(static_cast<long>(a.ticks.size()) - static_cast<long>(b.ticks.size()));
  if (length_diff > tol.event_ticks)
    c.failures.push_back(pair + "runs of " + std::to_string(a.ticks.size()) + " and " +
                         std::to_string(b.ticks.size()) + " ticks");
  c.same_final_state = !a.ticks.empty() && !b.ticks.empty() &&
                       a.ticks.back().telemetry.state == b.ticks.back().telemetry.state;
  if (!c.same_final_state)
    c.failures.push_back(pair + "final states differ: " + describe_final(a) + " | " +
                         describe_final(b));
  return c;
}

}  // namespace ropegrip::firmware::qemu::harness
