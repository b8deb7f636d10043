// The firmware's parameters on the wire (get_param / set_param, docs/protocol.md
// §4 "Parameters"): one table of ids, names, units and ranges, shared by the
// core, the SIL and the studio. Values travel as f32; integer parameters must
// be whole numbers.
#pragma once

#include <cstdint>

namespace ropegrip::firmware::core {

enum class ParamId : std::uint16_t {
  kMaxSpeedStepsPerS = 1,        // closing/opening speed bound, microsteps/s
  kAccelerationStepsPerS2 = 2,   // microsteps/s²
  kMaxTravelMicrosteps = 3,      // closing bound from the open limit
  kStuckTicks = 4,               // sensor-stuck fault after this many ticks (0 off)
  kHeartbeatTimeoutMs = 5,       // link-lost fault while not idle (0 off)
  kHomingSpeedStepsPerS = 6,     // speed of the search for the open-limit switch
  kBaselineTicks = 7,            // least idle readings before closing (≥ the tables')
  kTelemetryEveryTicks = 8,      // telemetry period in control ticks (0 none); the link's
  kControlPeriodS = 9,           // read-only: the control tick
  kMicrostepsPerMm = 10,         // read-only: from the sensing tables
  kForceToleranceFraction = 11,  // force control: settled within this fraction of the target
  kForceSettleTimeS = 12,        // force control: time constant of the approach
  kForceApproachGain = 13,       // force control: fraction of the predicted travel aimed at
};

struct ParamInfo {
  ParamId id;
  const char* name;
  const char* unit;
  float min;
  float max;
  bool integer;
  bool writable;
};

inline constexpr ParamInfo kParams[] = {
    {ParamId::kMaxSpeedStepsPerS, "max_speed_steps_per_s", "microsteps/s", 1.0f, 64000.0f, false,
     true},
    {ParamId::kAccelerationStepsPerS2, "acceleration_steps_per_s2", "microsteps/s^2", 1.0f, 1e7f,
     false, true},
    {ParamId::kMaxTravelMicrosteps, "max_travel_microsteps", "microsteps", 1.0f, 1e6f, true, true},
    {ParamId::kStuckTicks, "stuck_ticks", "ticks", 0.0f, 65535.0f, true, true},
    {ParamId::kHeartbeatTimeoutMs, "heartbeat_timeout_ms", "ms", 0.0f, 600000.0f, true, true},
    {ParamId::kHomingSpeedStepsPerS, "homing_speed_steps_per_s", "microsteps/s", 1.0f, 64000.0f,
     false, true},
    {ParamId::kBaselineTicks, "baseline_ticks", "ticks", 0.0f, 65535.0f, true, true},
    {ParamId::kTelemetryEveryTicks, "telemetry_every_ticks", "ticks", 0.0f, 65535.0f, true, true},
    {ParamId::kControlPeriodS, "control_period_s", "s", 0.0f, 1.0f, false, false},
    {ParamId::kMicrostepsPerMm, "microsteps_per_mm", "microsteps/mm", 0.0f, 1e6f, false, false},
    {ParamId::kForceToleranceFraction, "force_tolerance_fraction", "1", 0.001f, 0.5f, false, true},
    {ParamId::kForceSettleTimeS, "force_settle_time_s", "s", 0.005f, 10.0f, false, true},
    {ParamId::kForceApproachGain, "force_approach_gain", "1", 0.05f, 1.0f, false, true},
};
inline constexpr int kParamCount = sizeof kParams / sizeof kParams[0];

// nullptr for an unknown id.
constexpr const ParamInfo* find_param(std::uint16_t id) {
  for (const ParamInfo& p : kParams)
    if (static_cast<std::uint16_t>(p.id) == id) return &p;
  return nullptr;
}

enum class ParamResult : std::uint8_t {
  kOk = 0,
  kUnknown,   // no such id
  kBadValue,  // outside [min, max], not whole, or not finite
  kReadOnly,
  kWrongState,  // only while idle or in fault (the drive is still)
};

}  // namespace ropegrip::firmware::core
