// The SIL port's hardware (DESIGN.md §4 "sil"): the firmware core's HAL
// backed by the digital twin in the same process. The core commands drive
// positions and reads ADC codes exactly as on the board; the twin moves to
// each commanded position and answers with its sensors. The hidden truth is
// only reported (plant_truth), never handed to the core.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/protocol/messages.hpp"
#include "ropegrip/twin/gripper_twin.hpp"

namespace ropegrip::firmware::sil {

class TwinHal : public core::Hal {
 public:
  // The gripper boots `start_closed_microsteps` short of its open-limit
  // switch (as a real one may, after a power cut mid-grasp), so the core
  // must home. Throws std::invalid_argument for a case the twin refuses.
  TwinHal(const model::GripperConfig& config, const twin::GraspCase& grasp,
          long start_closed_microsteps);
  virtual ~TwinHal() = default;

  void set_motor_enabled(bool on) override { motor_enabled_ = on; }
  void command_position(std::int32_t microsteps) override;
  // Settles the twin where the drive now is and reads its sensors.
  void read_adc(std::uint16_t (&codes)[core::kFingerCount]) override;
  std::uint32_t now_us() override;
  void kick_watchdog() override { ++watchdog_kicks_; }
  bool watchdog_reset_at_boot() override { return false; }
  bool open_limit_active() override { return plant_microsteps() <= 0; }

  // One control period passes.
  void advance_clock() { ++tick_; }
  std::uint64_t tick() const { return tick_; }
  double control_period_s() const { return period_s_; }
  bool motor_enabled() const { return motor_enabled_; }
  // The twin's drive position: 0 where the open-limit switch closes.
  long plant_microsteps() const { return hal_microsteps_ + start_closed_; }
  std::uint64_t watchdog_kicks() const { return watchdog_kicks_; }
  // What the twin's reference sensor and truth say after the last read.
  protocol::PlantTruth truth(std::uint32_t time_us) const;
  const twin::GripperTwin& twin() const { return twin_; }

 private:
  twin::GripperTwin twin_;
  double period_s_;
  long start_closed_;
  long max_plant_microsteps_;
  long hal_microsteps_ = 0;  // the stepper's own count since power-up
  bool motor_enabled_ = false;
  std::uint64_t tick_ = 0;
  std::uint64_t watchdog_kicks_ = 0;
};

// The core's drive and timing parameters for a gripper config: the closing
// speed and acceleration, the travel bound and the control period.
core::CoreParams core_params(const model::GripperConfig& config);

}  // namespace ropegrip::firmware::sil
