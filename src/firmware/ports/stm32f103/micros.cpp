#include "ropegrip/firmware/ports/stm32f103/micros.hpp"

#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {

bool MicrosClock::start(std::uint32_t timer_hz) {
  const std::int32_t psc = micros_prescaler(timer_hz);
  if (psc < 0) return false;
  low_.CR1 = 0;
  high_.CR1 = 0;
  // TIM2: 1 MHz, full 16-bit range, TRGO on update.
  low_.PSC = static_cast<std::uint32_t>(psc);
  low_.ARR = 0xFFFF;
  low_.CR2 = tim::kMmsUpdate << tim::kCr2MmsShift;
  low_.EGR = tim::kEgrUg;  // load PSC now (this update reaches TIM3 before it runs)
  low_.CNT = 0;
  low_.SR = 0;
  // TIM3: counts TIM2's updates.
  high_.PSC = 0;
  high_.ARR = 0xFFFF;
  high_.SMCR = tim::kTsItr1 << tim::kSmcrTsShift | tim::kSmsExternalClock1 << tim::kSmcrSmsShift;
  high_.EGR = tim::kEgrUg;
  high_.CNT = 0;
  high_.SR = 0;
  high_.CR1 = tim::kCr1Cen;
  low_.CR1 = tim::kCr1Cen;
  return true;
}

std::uint32_t MicrosClock::now() const {
  std::uint32_t high = 0;
  std::uint32_t low = 0;
  for (int attempt = 0; attempt < 4; ++attempt) {
    high = high_.CNT & 0xFFFF;
    low = low_.CNT & 0xFFFF;
    if (low == 0) {
      // Just wrapped: TIM3 sees the trigger a few kernel cycles later. Wait
      // for the next microsecond (by then TIM3 has it) and read again.
      if (!wait_until(low_.CNT, 0xFFFF, 0, Until::kNotEqual, budget::kMicrosCarry)) break;
      continue;
    }
    if ((high_.CNT & 0xFFFF) == high) break;  // no carry between the reads
  }
  return high << 16 | low;
}

}  // namespace ropegrip::firmware::stm32f103
