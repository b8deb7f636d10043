// A free-running 32-bit microsecond clock in hardware: TIM2 counts 1 MHz
// and, at each wrap, its update event (TRGO) clocks TIM3 (slave, external
// clock mode 1 on ITR1). No interrupt, so no race with one; it wraps after
// 71.6 min like the core expects.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

// The prescaler for 1 MHz, or −1 if the timer clock is not a whole number of
// MHz.
constexpr std::int32_t micros_prescaler(std::uint32_t timer_hz) {
  if (timer_hz < 1'000'000 || timer_hz % 1'000'000 != 0 || timer_hz / 1'000'000 > 65536) return -1;
  return static_cast<std::int32_t>(timer_hz / 1'000'000 - 1);
}

class MicrosClock {
 public:
  MicrosClock(TimRegs& low, TimRegs& high) : low_(low), high_(high) {}
  // `timer_hz`: the TIM2/TIM3 kernel clock (ClockTree::tim2_hz).
  bool start(std::uint32_t timer_hz);
  std::uint32_t now() const;

 private:
  TimRegs& low_;   // TIM2: µs
  TimRegs& high_;  // TIM3: 65.536 ms units
};

}  // namespace ropegrip::firmware::stm32f103
