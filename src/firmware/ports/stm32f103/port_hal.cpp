#include "ropegrip/firmware/ports/stm32f103/port_hal.hpp"

#include "ropegrip/firmware/ports/stm32f103/gpio.hpp"
#include "ropegrip/firmware/ports/stm32f103/iwdg.hpp"

namespace ropegrip::firmware::stm32f103 {

namespace {
void drive(const OutputPin& pin, bool active) {
  if (pin.port != nullptr) write_pin(*pin.port, pin.index, active != pin.active_low);
}
}  // namespace

PortHal::PortHal(const PortHalParts& parts) : parts_(parts), home_(parts.home_debounce_ticks) {
  // The switch's state at boot, without waiting for the debounce (boot()
  // asks for it before the first tick).
  home_.reset(home_raw());
}

bool PortHal::home_raw() const {
  if (parts_.home.port == nullptr) return false;
  return read_pin(*parts_.home.port, parts_.home.index) != parts_.home.active_low;
}

void PortHal::sample_inputs() {
  home_.update(home_raw());
}

void PortHal::set_motor_enabled(bool on) {
  // Off: no pulse may follow, so the timer stops before the driver does.
  if (!on && parts_.step != nullptr) parts_.step->stop();
  drive(parts_.enable, on);
  enabled_ = on;
}

void PortHal::command_position(std::int32_t microsteps) {
  if (enabled_ && parts_.step != nullptr) parts_.step->command(microsteps);
}

void PortHal::read_adc(std::uint16_t (&codes)[core::kFingerCount]) {
  if (parts_.adc != nullptr) {
    parts_.adc->read_mean(codes, core::kFingerCount);
  } else {
    for (std::uint16_t& c : codes) c = AdcScanner::kNoReading;
  }
}

std::uint32_t PortHal::now_us() {
  return parts_.clock != nullptr ? parts_.clock->now() : 0;
}

void PortHal::kick_watchdog() {
  if (parts_.iwdg != nullptr) kick_iwdg(*parts_.iwdg);
}

}  // namespace ropegrip::firmware::stm32f103
