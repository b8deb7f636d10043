#include "ropegrip/firmware/ports/stm32f103/gpio.hpp"

namespace ropegrip::firmware::stm32f103 {

void configure_pin(GpioRegs& port, int index, PinMode mode) {
  if (index < 0 || index > 15) return;
  // The pull direction first, so a pulled input never floats the other way.
  if (mode == PinMode::kInputPullUp) write_pin(port, index, true);
  if (mode == PinMode::kInputPullDown) write_pin(port, index, false);
  Reg& cr = index < 8 ? port.CRL : port.CRH;
  const unsigned shift = static_cast<unsigned>(index % 8) * 4;
  cr = (cr & ~(0xFu << shift)) | pin_config_bits(mode) << shift;
}

}  // namespace ropegrip::firmware::stm32f103
