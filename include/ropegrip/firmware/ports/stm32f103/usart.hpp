// USART1 (RM0008 §27): the baud-rate divisor for 16× oversampling, and the
// host link as a core::SerialPort: 8N1, an interrupt-driven receive ring and
// an interrupt-driven transmit ring (TXE interrupt while bytes wait).
#pragma once

#include <cstddef>
#include <cstdint>

#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/firmware/ports/stm32f103/byte_ring.hpp"
#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

enum class BaudStatus : std::uint8_t {
  kOk = 0,
  kZero,       // baud 0 or no clock
  kTooFast,    // USARTDIV < 1 (BRR < 16): above f_PCLK / 16
  kTooSlow,    // BRR above 0xFFFF
  kTooCoarse,  // the nearest divisor is off by more than the allowed error
};
const char* to_string(BaudStatus status);

// USARTDIV = f_PCLK / (16 · baud) in 1/16 steps: BRR = mantissa << 4 |
// fraction = round(f_PCLK / baud) (RM0008 §27.3.4).
struct BaudSetup {
  BaudStatus status = BaudStatus::kZero;
  std::uint32_t brr = 0;
  std::uint32_t actual_baud = 0;
  std::int32_t error_ppm = 0;  // (actual − wanted) / wanted, parts per million
};

// The default tolerance: 2 % (each side of an 8N1 link may be off ~2 %).
inline constexpr std::uint32_t kMaxBaudErrorPpm = 20'000;

constexpr BaudSetup compute_baud(std::uint32_t pclk_hz, std::uint32_t baud,
                                 std::uint32_t max_error_ppm = kMaxBaudErrorPpm) {
  BaudSetup s;
  if (pclk_hz == 0 || baud == 0) return s;
  const std::uint64_t brr = (static_cast<std::uint64_t>(pclk_hz) + baud / 2) / baud;
  if (brr < 16) {
    s.status = BaudStatus::kTooFast;
    return s;
  }
  if (brr > 0xFFFF) {
    s.status = BaudStatus::kTooSlow;
    return s;
  }
  s.brr = static_cast<std::uint32_t>(brr);
  s.actual_baud = static_cast<std::uint32_t>((pclk_hz + brr / 2) / brr);
  const std::int64_t diff =
      static_cast<std::int64_t>(pclk_hz) * 1'000'000 / static_cast<std::int64_t>(brr) -
      static_cast<std::int64_t>(baud) * 1'000'000;
  s.error_ppm = static_cast<std::int32_t>(diff / static_cast<std::int64_t>(baud));
  const std::int32_t abs_ppm = s.error_ppm < 0 ? -s.error_ppm : s.error_ppm;
  s.status = static_cast<std::uint32_t>(abs_ppm) <= max_error_ppm ? BaudStatus::kOk
                                                                  : BaudStatus::kTooCoarse;
  return s;
}

struct UsartCounters {
  std::uint32_t rx_overflows = 0;  // received with the ring full (byte lost)
  std::uint32_t rx_overruns = 0;   // ORE: a byte lost in hardware
  std::uint32_t rx_errors = 0;     // framing or noise error on a byte
  std::uint32_t tx_dropped = 0;    // write()s refused for lack of room
};

class UsartPort final : public core::SerialPort {
 public:
  static constexpr std::size_t kRxBytes = 512;
  static constexpr std::size_t kTxBytes = 512;

  explicit UsartPort(UsartRegs& regs) : regs_(regs) {}

  // 8 data bits, no parity, 1 stop bit; RX interrupt on, TX on. The NVIC
  // line is the caller's (irq::kUsart1).
  BaudStatus configure(std::uint32_t pclk_hz, std::uint32_t baud);

  bool read_byte(std::uint8_t* out) override;
  // All of `data` or, if the ring lacks room, none of it (a frame is never
  // cut; the host sees a missing frame, not a corrupt one).
  void write(const std::uint8_t* data, std::size_t size) override;

  // From USART1_IRQHandler.
  void on_interrupt();
  // Sends what is queued by polling TXE (a fault or panic path).
  bool drain_polling(std::uint32_t budget_per_byte);

  bool rx_pending() const { return !rx_.empty(); }
  bool tx_idle() const { return tx_.empty(); }
  const UsartCounters& counters() const { return counters_; }

 private:
  UsartRegs& regs_;
  ByteRing<kRxBytes> rx_;
  ByteRing<kTxBytes> tx_;
  UsartCounters counters_;
};

}  // namespace ropegrip::firmware::stm32f103
