#include "ropegrip/firmware/ports/sil/twin_hal.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "ropegrip/model/drive_train.hpp"

namespace ropegrip::firmware::sil {

TwinHal::TwinHal(const model::GripperConfig& config, const twin::GraspCase& grasp,
                 long start_closed_microsteps)
    : twin_(config, grasp),
      period_s_(1.0 / config.grasp.control_rate_hz),
      start_closed_(start_closed_microsteps),
      max_plant_microsteps_(static_cast<long>(
          std::floor(config.linkage.max_travel_mm * model::microsteps_per_mm(config.drive)))) {
  // It boots in free space: short of where the fingers first touch the
  // object (the twin settles each tick from the last, not from a jump into it).
  const double steps_per_mm = model::microsteps_per_mm(config.drive);
  const long first_touch =
      static_cast<long>(std::floor(twin_.placement().contact_travel_mm * steps_per_mm));
  const long limit = std::min(max_plant_microsteps_, first_touch - 1);
  if (start_closed_microsteps < 0 || start_closed_microsteps > limit) {
    throw std::invalid_argument(
        "--start-closed-microsteps " + std::to_string(start_closed_microsteps) +
        ": expected 0 … " + std::to_string(limit) + " (the fingers first touch this object " +
        std::to_string(first_touch) + " microsteps from the open limit)");
  }
  // Get there in 1 mm moves, as the default 400-microstep start does in
  // one: a quasi-static solve cannot jump the fingers across their travel.
  const long stride = static_cast<long>(std::floor(steps_per_mm));
  for (long p = stride; p < start_closed_; p += stride) twin_.step(0.0, p);
}

void TwinHal::command_position(std::int32_t microsteps) {
  if (motor_enabled_) hal_microsteps_ = microsteps;  // a disabled driver takes no steps
}

void TwinHal::read_adc(std::uint16_t (&codes)[core::kFingerCount]) {
  // The mechanism's end stops: the switch sits at 0, the linkage ends at
  // max travel; the stepper cannot push the sleeve past either.
  const long plant = std::clamp(plant_microsteps(), 0L, max_plant_microsteps_);
  const twin::TwinSample& s = twin_.step(static_cast<double>(tick_) * period_s_, plant);
  for (int i = 0; i < core::kFingerCount; ++i)
    codes[i] = static_cast<std::uint16_t>(s.fingers[static_cast<std::size_t>(i)].adc_code);
}

std::uint32_t TwinHal::now_us() {
  return static_cast<std::uint32_t>(
      static_cast<std::uint64_t>(std::llround(static_cast<double>(tick_) * period_s_ * 1e6)));
}

protocol::PlantTruth TwinHal::truth(std::uint32_t time_us) const {
  protocol::PlantTruth t;
  t.time_us = time_us;
  t.plant_microsteps = static_cast<std::int32_t>(twin_.last().microsteps);
  for (int i = 0; i < core::kFingerCount; ++i) {
    const twin::FingerSample& f = twin_.last().fingers[static_cast<std::size_t>(i)];
    protocol::FingerTruth& out = t.fingers[static_cast<std::size_t>(i)];
    out.reference_force_n = static_cast<float>(f.reference_force_n);
    out.true_force_n = static_cast<float>(f.true_force_n);
    out.true_position_mm = f.in_contact ? static_cast<float>(f.true_position_s_mm) : 0.0f;
    out.in_contact = f.in_contact ? 1 : 0;
  }
  return t;
}

core::CoreParams core_params(const model::GripperConfig& config) {
  const double steps_per_mm = model::microsteps_per_mm(config.drive);
  core::CoreParams p;
  p.control_period_s = static_cast<float>(1.0 / config.grasp.control_rate_hz);
  p.max_speed_steps_per_s = static_cast<float>(config.grasp.closing_speed_mm_per_s * steps_per_mm);
  p.acceleration_steps_per_s2 =
      static_cast<float>(config.grasp.acceleration_mm_per_s2 * steps_per_mm);
  p.max_travel_microsteps =
      static_cast<std::int32_t>(std::floor(config.linkage.max_travel_mm * steps_per_mm));
  return p;
}

}  // namespace ropegrip::firmware::sil
