#include "ropegrip/firmware/ports/qemu/usart.hpp"

namespace ropegrip::firmware::qemu {

static_assert((QemuUsart::kRxBytes & (QemuUsart::kRxBytes - 1)) == 0, "a power of two");
static_assert(std::atomic<std::uint16_t>::is_always_lock_free);

bool QemuUsart::enable(std::uint32_t pclk_hz, std::uint32_t baud) {
  const stm32f103::BaudSetup baud_setup = stm32f103::compute_baud(pclk_hz, baud);
  regs_.CR1 = 0;  // UE off while the format changes
  if (baud_setup.status != stm32f103::BaudStatus::kOk) return false;
  regs_.CR2 = 0;  // 1 stop bit
  regs_.CR3 = 0;  // no flow control, no DMA
  regs_.BRR = baud_setup.brr;
  // M = 0 (8 data bits), no parity. Bytes that arrive before UE are lost
  // (QEMU drops them): the image sends its banner only after this.
  regs_.CR1 = usart::kCr1Ue | usart::kCr1Te | usart::kCr1Re | usart::kCr1RxneIe;
  return true;
}

bool QemuUsart::read_byte(std::uint8_t* out) {
  const std::uint16_t tail = tail_.load(std::memory_order_relaxed);
  if (tail == head_.load(std::memory_order_acquire)) return false;
  *out = rx_[tail];
  tail_.store(static_cast<std::uint16_t>((tail + 1) & (kRxBytes - 1)), std::memory_order_release);
  return true;
}

void QemuUsart::write(const std::uint8_t* data, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) {
    std::uint32_t spins = 0;
    while ((regs_.SR & usart::kSrTxe) == 0) {
      if (++spins >= kTxeSpinLimit) {
        ++counters_.tx_timeouts;
        return;
      }
    }
    regs_.DR = data[i];
    ++counters_.bytes_out;
  }
}

void QemuUsart::on_interrupt() {
  const std::uint32_t sr = regs_.SR;
  if ((sr & (usart::kSrRxne | usart::kSrOre)) == 0) return;
  // Reading SR then DR clears RXNE and the error flags (RM0008 §27.6.1).
  const auto byte = static_cast<std::uint8_t>(regs_.DR);
  if ((sr & (usart::kSrOre | usart::kSrFe | usart::kSrNe | usart::kSrPe)) != 0)
    ++counters_.rx_errors;
  if ((sr & usart::kSrRxne) == 0) return;
  const std::uint16_t head = head_.load(std::memory_order_relaxed);
  const auto next = static_cast<std::uint16_t>((head + 1) & (kRxBytes - 1));
  if (next == tail_.load(std::memory_order_acquire)) {
    ++counters_.rx_overflows;
    return;
  }
  rx_[head] = byte;
  head_.store(next, std::memory_order_release);
}

}  // namespace ropegrip::firmware::qemu
