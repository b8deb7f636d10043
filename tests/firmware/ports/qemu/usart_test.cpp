// The QEMU image's USART1 driver against a fake register block: the divisor,
// the control bits, transmit by polling TXE (and a TXE that never comes),
// and the receive interrupt into the ring.
#include "ropegrip/firmware/ports/qemu/usart.hpp"

#include <gtest/gtest.h>

namespace ropegrip::firmware::qemu {
namespace {

TEST(QemuUsart, TheDivisorRoundsPclkOverBaud) {
  EXPECT_EQ(usart_brr(24'000'000, 115'200), 208u);  // 24e6 / 115200 = 208.3
  EXPECT_EQ(usart_brr(24'000'000, 9'600), 2500u);
  EXPECT_EQ(usart_brr(72'000'000, 115'200), 625u);
  EXPECT_EQ(usart_brr(24'000'000, 1'500'000), 16u);  // the fastest: f / 16
  EXPECT_EQ(usart_brr(24'000'000, 2'000'000), 0u);   // below 16
  EXPECT_EQ(usart_brr(24'000'000, 300), 0u);         // above 0xFFFF
  EXPECT_EQ(usart_brr(24'000'000, 0), 0u);
}

TEST(QemuUsart, EnableSets8N1WithTheReceiveInterrupt) {
  UsartRegisters regs{};
  regs.cr2 = 0x3000;  // 2 stop bits, from before
  QemuUsart usart(regs);
  ASSERT_TRUE(usart.enable(24'000'000, 115'200));
  EXPECT_EQ(regs.brr, 208u);
  EXPECT_EQ(regs.cr1, usart::kCr1Ue | usart::kCr1Te | usart::kCr1Re | usart::kCr1RxneIe);
  EXPECT_EQ(regs.cr1 & usart::kCr1TxeIe, 0u);  // QEMU never raises TXE: no interrupt for it
  EXPECT_EQ(regs.cr2, 0u);
  EXPECT_EQ(regs.cr3, 0u);
}

TEST(QemuUsart, AnUnreachableRateLeavesTheUartOff) {
  UsartRegisters regs{};
  regs.cr1 = usart::kCr1Ue;
  QemuUsart usart(regs);
  EXPECT_FALSE(usart.enable(24'000'000, 2'000'000));
  EXPECT_EQ(regs.cr1, 0u);
}

TEST(QemuUsart, WritesPollTxeAndGiveUpOnAWedgedTransmitter) {
  UsartRegisters regs{};
  QemuUsart usart(regs);
  regs.sr = usart::kSrTxe | usart::kSrTc;
  const std::uint8_t bytes[] = {0x00, 0x42, 0x7F};
  usart.write(bytes, sizeof bytes);
  EXPECT_EQ(regs.dr, 0x7Fu);  // the last one written
  EXPECT_EQ(usart.counters().bytes_out, 3u);
  regs.sr = 0;  // TXE never comes
  regs.dr = 0;
  usart.write(bytes, sizeof bytes);
  EXPECT_EQ(regs.dr, 0u);
  EXPECT_EQ(usart.counters().bytes_out, 3u);
  EXPECT_EQ(usart.counters().tx_timeouts, 1u);  // once per write, the rest dropped
}

TEST(QemuUsart, TheReceiveInterruptFillsTheRingInOrder) {
  UsartRegisters regs{};
  QemuUsart usart(regs);
  EXPECT_TRUE(usart.rx_empty());
  for (std::uint32_t b : {0x10u, 0x00u, 0xFFu}) {
    regs.sr = usart::kSrRxne;
    regs.dr = b;
    usart.on_interrupt();
  }
  regs.sr = 0;  // a spurious interrupt takes nothing
  regs.dr = 0x55;
  usart.on_interrupt();
  std::uint8_t out = 0;
  ASSERT_TRUE(usart.read_byte(&out));
  EXPECT_EQ(out, 0x10);
  ASSERT_TRUE(usart.read_byte(&out));
  EXPECT_EQ(out, 0x00);
  ASSERT_TRUE(usart.read_byte(&out));
  EXPECT_EQ(out, 0xFF);
  EXPECT_FALSE(usart.read_byte(&out));
  EXPECT_TRUE(usart.rx_empty());
}

TEST(QemuUsart, ErrorsAreCountedAndAFullRingLosesTheByte) {
  UsartRegisters regs{};
  QemuUsart usart(regs);
  regs.sr = usart::kSrRxne | usart::kSrOre;  // an overrun: this byte still goes in
  regs.dr = 0;
  usart.on_interrupt();
  EXPECT_EQ(usart.counters().rx_errors, 1u);
  // 4 more than the ring holds (kRxBytes − 1).
  for (std::size_t i = 1; i < QemuUsart::kRxBytes + 3; ++i) {
    regs.sr = usart::kSrRxne;
    regs.dr = static_cast<std::uint32_t>(i & 0xFF);
    usart.on_interrupt();
  }
  EXPECT_EQ(usart.counters().rx_overflows, 4u);
  std::uint8_t out = 0;
  std::size_t n = 0;
  while (usart.read_byte(&out)) {
    EXPECT_EQ(out, n & 0xFF);
    ++n;
  }
  EXPECT_EQ(n, QemuUsart::kRxBytes - 1);
}

}  // namespace
}  // namespace ropegrip::firmware::qemu
