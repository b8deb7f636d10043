// USART1 of QEMU's stm32vldiscovery (an STM32F1-family USART, RM0008 §27,
// emulated by QEMU's stm32f2xx_usart): 8N1, an interrupt-driven receive ring
// and a transmitter that polls TXE (QEMU never raises the TX-empty
// interrupt, and writes each byte synchronously, so TXE is always set
// there). Written against a register block so that the host tests drive it
// with a fake one.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/firmware/ports/stm32f103/registers.hpp"
#include "ropegrip/firmware/ports/stm32f103/usart.hpp"

namespace ropegrip::firmware::qemu {

// The STM32F1 family's USART: the same register block, bits and divisor as
// the STM32F103 port's (RM0008 §27; the STM32F100 of RM0041 has the same).
using UsartRegs = stm32f103::UsartRegs;
namespace usart = stm32f103::usart;

struct UsartCounters {
  std::uint32_t rx_overflows = 0;  // a byte arrived with the ring full: lost
  std::uint32_t rx_errors = 0;     // overrun, framing, noise or parity flag on a byte
  std::uint32_t tx_timeouts = 0;   // TXE never came: the rest of that write was dropped
  std::uint32_t bytes_out = 0;
};

class QemuUsart final : public core::SerialPort {
 public:
  static constexpr std::size_t kRxBytes = 256;  // a power of two; holds kRxBytes − 1
  // TXE polls per byte before the rest of a frame is dropped (a wedged
  // transmitter must not hang the control loop; QEMU never takes one).
  static constexpr std::uint32_t kTxeSpinLimit = 100'000;

  explicit QemuUsart(UsartRegs& regs) : regs_(regs) {}

  // 8N1 at `baud`, receiver, transmitter and the RXNE interrupt on (the
  // NVIC line is the caller's). False, and the UART left off, if
  // stm32f103::compute_baud finds no divisor within its 2 %.
  bool enable(std::uint32_t pclk_hz, std::uint32_t baud);

  bool read_byte(std::uint8_t* out) override;
  void write(const std::uint8_t* data, std::size_t size) override;

  // From USART1_IRQHandler: RXNE → the ring.
  void on_interrupt();
  bool rx_empty() const {
    return head_.load(std::memory_order_acquire) == tail_.load(std::memory_order_acquire);
  }
  const UsartCounters& counters() const { return counters_; }

 private:
  UsartRegs& regs_;
  std::uint8_t rx_[kRxBytes] = {};
  std::atomic<std::uint16_t> head_{0};  // written by the interrupt
  std::atomic<std::uint16_t> tail_{0};  // written by the main loop
  UsartCounters counters_;
};

}  // namespace ropegrip::firmware::qemu
