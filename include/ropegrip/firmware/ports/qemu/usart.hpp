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

namespace ropegrip::firmware::qemu {

struct UsartRegisters {
  volatile std::uint32_t sr;    // 0x00 status
  volatile std::uint32_t dr;    // 0x04 data
  volatile std::uint32_t brr;   // 0x08 baud rate
  volatile std::uint32_t cr1;   // 0x0C
  volatile std::uint32_t cr2;   // 0x10
  volatile std::uint32_t cr3;   // 0x14
  volatile std::uint32_t gtpr;  // 0x18
};

namespace usart {
inline constexpr std::uint32_t kSrPe = 1u << 0;
inline constexpr std::uint32_t kSrFe = 1u << 1;
inline constexpr std::uint32_t kSrNe = 1u << 2;
inline constexpr std::uint32_t kSrOre = 1u << 3;
inline constexpr std::uint32_t kSrRxne = 1u << 5;
inline constexpr std::uint32_t kSrTc = 1u << 6;
inline constexpr std::uint32_t kSrTxe = 1u << 7;
inline constexpr std::uint32_t kCr1Re = 1u << 2;
inline constexpr std::uint32_t kCr1Te = 1u << 3;
inline constexpr std::uint32_t kCr1RxneIe = 1u << 5;
inline constexpr std::uint32_t kCr1TxeIe = 1u << 7;
inline constexpr std::uint32_t kCr1Ue = 1u << 13;
// TXE polls per byte before the rest of a frame is dropped (a wedged
// transmitter must not hang the control loop; QEMU never takes one).
inline constexpr std::uint32_t kTxeSpinLimit = 100'000;
}  // namespace usart

// BRR for 16× oversampling: round(f_PCLK / baud) (mantissa << 4 | fraction);
// 0 if the rate is not reachable (below 16 or above 0xFFFF).
constexpr std::uint32_t usart_brr(std::uint32_t pclk_hz, std::uint32_t baud) {
  if (baud == 0) return 0;
  const std::uint64_t brr = (static_cast<std::uint64_t>(pclk_hz) + baud / 2) / baud;
  return brr < 16 || brr > 0xFFFF ? 0 : static_cast<std::uint32_t>(brr);
}

struct UsartCounters {
  std::uint32_t rx_overflows = 0;  // a byte arrived with the ring full: lost
  std::uint32_t rx_errors = 0;     // overrun, framing, noise or parity flag on a byte
  std::uint32_t tx_timeouts = 0;   // TXE never came: the rest of that write was dropped
  std::uint32_t bytes_out = 0;
};

class QemuUsart final : public core::SerialPort {
 public:
  static constexpr std::size_t kRxBytes = 256;  // a power of two; holds kRxBytes − 1

  explicit QemuUsart(UsartRegisters& regs) : regs_(regs) {}

  // 8N1 at `baud`, receiver, transmitter and the RXNE interrupt on (the
  // NVIC line is the caller's). False, and the UART left off, if the
  // divisor is out of range.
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
  UsartRegisters& regs_;
  std::uint8_t rx_[kRxBytes] = {};
  std::atomic<std::uint16_t> head_{0};  // written by the interrupt
  std::atomic<std::uint16_t> tail_{0};  // written by the main loop
  UsartCounters counters_;
};

}  // namespace ropegrip::firmware::qemu
