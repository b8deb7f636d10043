// GPIO (RM0008 §9.2): the 4-bit CNF/MODE field of a pin in CRL/CRH, set and
// reset through BSRR (atomic, no read-modify-write of ODR).
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

enum class PinMode : std::uint8_t {
  kAnalog,  // ADC input: digital path off
  kInputFloating,
  kInputPullUp,    // CNF = 10 with ODR = 1
  kInputPullDown,  // CNF = 10 with ODR = 0
  kOutput2MHz,     // push-pull, slow edges (enable, direction, LED)
  kOutputOpenDrain2MHz,
  kAltOutput50MHz,  // alternate function push-pull (timer channel, USART TX)
};

// The CNF[1:0] MODE[1:0] nibble of RM0008 §9.2.1.
constexpr std::uint32_t pin_config_bits(PinMode mode) {
  switch (mode) {
    case PinMode::kAnalog:
      return 0x0;  // CNF 00, MODE 00
    case PinMode::kInputFloating:
      return 0x4;  // CNF 01, MODE 00
    case PinMode::kInputPullUp:
    case PinMode::kInputPullDown:
      return 0x8;  // CNF 10, MODE 00
    case PinMode::kOutput2MHz:
      return 0x2;  // CNF 00, MODE 10
    case PinMode::kOutputOpenDrain2MHz:
      return 0x6;  // CNF 01, MODE 10
    case PinMode::kAltOutput50MHz:
      return 0xB;  // CNF 10, MODE 11
  }
  return 0x4;
}

// Sets the pin's mode (and, for the pulled inputs, the pull direction).
void configure_pin(GpioRegs& port, int index, PinMode mode);

inline void write_pin(GpioRegs& port, int index, bool high) {
  port.BSRR = high ? 1u << index : 1u << (index + 16);
}
inline bool read_pin(const GpioRegs& port, int index) {
  return (port.IDR >> index & 1u) != 0;
}

}  // namespace ropegrip::firmware::stm32f103
