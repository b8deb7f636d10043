// The QEMU port's hardware (DESIGN.md §4 "qemu"): hardware in the loop. The
// plant (the digital twin) runs on the host; each control tick it sends a
// hil_sensor_sample (time, three ADC codes, the open-limit switch) and the
// firmware answers with a hil_step_position (docs/protocol.md, docs/qemu.md).
// HilHal is the core's Hal backed by the last sample; the position the core
// commands is what the port sends back. Portable: the same code runs in the
// ARM image and, for the harness's own tests, on the host.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/core/core_link.hpp"
#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/protocol/messages.hpp"

namespace ropegrip::firmware::qemu {

class HilHal final : public core::Hal, public core::HilSink {
 public:
  // A disabled driver takes no steps: the position only follows while enabled.
  void set_motor_enabled(bool on) override { motor_enabled_ = on; }
  void command_position(std::int32_t microsteps) override {
    if (motor_enabled_) position_ = microsteps;
  }
  void read_adc(std::uint16_t (&codes)[core::kFingerCount]) override {
    for (int i = 0; i < core::kFingerCount; ++i)
      codes[i] = sample_.adc_codes[static_cast<unsigned>(i)];
  }
  // The plant's clock: the time of the last sample.
  std::uint32_t now_us() override { return sample_.time_us; }
  void kick_watchdog() override { ++watchdog_kicks_; }
  bool watchdog_reset_at_boot() override { return false; }
  bool open_limit_active() override { return (sample_.switches & protocol::kSwitchOpenLimit) != 0; }

  void on_sensor_sample(const protocol::HilSensorSample& sample) override {
    sample_ = sample;
    pending_ = true;
    ++samples_;
  }
  // True once per sample received (the port then runs one tick).
  bool take_sample() {
    const bool was = pending_;
    pending_ = false;
    return was;
  }

  std::int32_t position() const { return position_; }
  bool motor_enabled() const { return motor_enabled_; }
  std::uint32_t samples() const { return samples_; }
  std::uint32_t watchdog_kicks() const { return watchdog_kicks_; }
  const protocol::HilSensorSample& sample() const { return sample_; }

 private:
  protocol::HilSensorSample sample_{};
  bool pending_ = false;
  bool motor_enabled_ = false;
  std::int32_t position_ = 0;
  std::uint32_t samples_ = 0;
  std::uint32_t watchdog_kicks_ = 0;
};

}  // namespace ropegrip::firmware::qemu
