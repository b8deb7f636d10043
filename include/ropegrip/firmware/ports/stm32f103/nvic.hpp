// NVIC and system-handler priorities (PM0056 §4.3, §4.4.8).
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

inline void nvic_set_priority(NvicRegs& nvic, int irq, std::uint8_t priority) {
  nvic.IP[irq] = priority;
}
inline void nvic_enable(NvicRegs& nvic, int irq) {
  nvic.ISER[irq >> 5] = 1u << (irq & 31);  // write 1 to set; zeros do nothing
}
inline void nvic_disable(NvicRegs& nvic, int irq) {
  nvic.ICER[irq >> 5] = 1u << (irq & 31);
}
// SysTick is system handler 15: SHPR3 bits 31:24.
inline void set_systick_priority(ScbRegs& scb, std::uint8_t priority) {
  scb.SHPR3 = (scb.SHPR3 & 0x00FF'FFFFu) | static_cast<std::uint32_t>(priority) << 24;
}

}  // namespace ropegrip::firmware::stm32f103
