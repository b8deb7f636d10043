// The MCU side of the wait seam (mmio.hpp): bounded busy loops. Not part of
// the drivers library: the host tests link their peripheral model instead.
#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {

bool wait_until(const Reg& reg, std::uint32_t mask, std::uint32_t value, Until until,
                std::uint32_t budget) {
  for (std::uint32_t i = 0; i <= budget; ++i) {
    const bool equal = (reg & mask) == value;
    if (equal == (until == Until::kEqual)) return true;
  }
  return false;
}

void spin(std::uint32_t iterations) {
  for (std::uint32_t i = 0; i < iterations; ++i) __asm__ volatile("nop");
}

}  // namespace ropegrip::firmware::stm32f103
