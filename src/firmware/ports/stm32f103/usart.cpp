#include "ropegrip/firmware/ports/stm32f103/usart.hpp"

#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {

const char* to_string(BaudStatus status) {
  switch (status) {
    case BaudStatus::kOk:
      return "ok";
    case BaudStatus::kZero:
      return "no baud rate or clock";
    case BaudStatus::kTooFast:
      return "baud rate above f_PCLK / 16";
    case BaudStatus::kTooSlow:
      return "baud rate below f_PCLK / 65535";
    case BaudStatus::kTooCoarse:
      return "no divisor within the allowed baud-rate error";
  }
  return "?";
}

BaudStatus UsartPort::configure(std::uint32_t pclk_hz, std::uint32_t baud) {
  const BaudSetup setup = compute_baud(pclk_hz, baud);
  if (setup.status != BaudStatus::kOk) return setup.status;
  regs_.CR1 = 0;  // UE off while the format changes
  regs_.CR2 = 0;  // 1 stop bit
  regs_.CR3 = 0;  // no flow control, no DMA
  regs_.BRR = setup.brr;
  // 8 data bits (M = 0), no parity; receiver, transmitter, RXNE interrupt
  // (which also fires on an overrun). TXEIE is set while bytes wait.
  regs_.CR1 = usart::kCr1Ue | usart::kCr1Te | usart::kCr1Re | usart::kCr1RxneIe;
  return BaudStatus::kOk;
}

bool UsartPort::read_byte(std::uint8_t* out) {
  return rx_.pop(out);
}

void UsartPort::write(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return;
  if (tx_.free_space() < size) {
    ++counters_.tx_dropped;
    return;
  }
  for (std::size_t i = 0; i < size; ++i) tx_.push(data[i]);
  // Read-modify-write against the handler, which only ever clears TXEIE
  // when it finds the ring empty: at worst a stale TXEIE = 1 lands after
  // that, and the next TXE interrupt clears it again.
  regs_.CR1 = regs_.CR1 | usart::kCr1TxeIe;
}

void UsartPort::on_interrupt() {
  const std::uint32_t sr = regs_.SR;
  constexpr std::uint32_t kRxFlags =
      usart::kSrRxne | usart::kSrOre | usart::kSrFe | usart::kSrNe | usart::kSrPe;
  if ((sr & kRxFlags) != 0) {
    // Reading SR then DR clears RXNE and the error flags (RM0008 §27.6.1).
    const auto byte = static_cast<std::uint8_t>(regs_.DR);
    if ((sr & usart::kSrOre) != 0) ++counters_.rx_overruns;
    if ((sr & (usart::kSrFe | usart::kSrNe | usart::kSrPe)) != 0) ++counters_.rx_errors;
    // A byte with a framing error still goes in: the frame's CRC decides.
    if ((sr & usart::kSrRxne) != 0 && !rx_.push(byte)) ++counters_.rx_overflows;
  }
  if ((sr & usart::kSrTxe) != 0 && (regs_.CR1 & usart::kCr1TxeIe) != 0) {
    std::uint8_t byte = 0;
    if (tx_.pop(&byte)) {
      regs_.DR = byte;
    } else {
      regs_.CR1 = regs_.CR1 & ~usart::kCr1TxeIe;
    }
  }
}

bool UsartPort::drain_polling(std::uint32_t budget_per_byte) {
  regs_.CR1 = regs_.CR1 & ~usart::kCr1TxeIe;
  std::uint8_t byte = 0;
  while (tx_.pop(&byte)) {
    if (!wait_until(regs_.SR, usart::kSrTxe, usart::kSrTxe, Until::kEqual, budget_per_byte))
      return false;
    regs_.DR = byte;
  }
  return wait_until(regs_.SR, usart::kSrTc, usart::kSrTc, Until::kEqual, budget_per_byte);
}

}  // namespace ropegrip::firmware::stm32f103
