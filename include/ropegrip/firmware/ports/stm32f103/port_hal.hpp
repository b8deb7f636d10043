// core::Hal on the STM32F103: the drivers put together. Everything runs in
// the main loop's context (the tick is a flag the SysTick handler raises),
// so nothing here is shared with an interrupt handler.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/firmware/ports/stm32f103/adc.hpp"
#include "ropegrip/firmware/ports/stm32f103/micros.hpp"
#include "ropegrip/firmware/ports/stm32f103/registers.hpp"
#include "ropegrip/firmware/ports/stm32f103/step_timer.hpp"

namespace ropegrip::firmware::stm32f103 {

// A level that changes only after `ticks` equal samples in a row.
class Debouncer {
 public:
  explicit Debouncer(int ticks) : ticks_(ticks < 1 ? 1 : ticks) {}
  void reset(bool level) {
    level_ = level;
    run_ = 0;
  }
  bool update(bool sample) {
    if (sample == level_) {
      run_ = 0;
    } else if (++run_ >= ticks_) {
      level_ = sample;
      run_ = 0;
    }
    return level_;
  }
  bool level() const { return level_; }

 private:
  int ticks_;
  int run_ = 0;
  bool level_ = false;
};

struct OutputPin {
  GpioRegs* port = nullptr;
  int index = 0;
  bool active_low = false;
};

struct PortHalParts {
  StepTimer* step = nullptr;
  AdcScanner* adc = nullptr;
  MicrosClock* clock = nullptr;
  IwdgRegs* iwdg = nullptr;
  OutputPin enable;  // stepper driver enable
  OutputPin home;    // the open-limit switch (an input; active_low: closed = low)
  int home_debounce_ticks = 3;
  bool watchdog_reset_at_boot = false;  // RCC_CSR.IWDGRSTF, read before it was cleared
};

class PortHal final : public core::Hal {
 public:
  explicit PortHal(const PortHalParts& parts);

  // Once per tick before GripperCore::tick(): samples the home switch.
  void sample_inputs();

  void set_motor_enabled(bool on) override;
  void command_position(std::int32_t microsteps) override;
  void read_adc(std::uint16_t (&codes)[core::kFingerCount]) override;
  std::uint32_t now_us() override;
  void kick_watchdog() override;
  bool watchdog_reset_at_boot() override { return parts_.watchdog_reset_at_boot; }
  bool open_limit_active() override { return home_.level(); }

  bool motor_enabled() const { return enabled_; }

 private:
  bool home_raw() const;

  PortHalParts parts_;
  Debouncer home_;
  bool enabled_ = false;
};

}  // namespace ropegrip::firmware::stm32f103
