// The QEMU image's USART1 driver against a fake register block (the divisor
// itself is stm32f103::compute_baud's, tested with that port): the control bits, transmit by
// polling TXE (and a TXE that never comes), and the receive interrupt into the ring.
#include "ropegrip/firmware/ports/qemu/usart.hpp"

#include <gtest/gtest.h>

#include <utility>

namespace ropegrip::firmware::qemu {
namespace {

TEST(QemuUsart, EnableSets8N1WithTheReceiveInterrupt) {
  UsartRegs regs{};
  regs.CR2 = 0x3000;  // 2 stop bits, from before
  QemuUsart usart(regs);
  ASSERT_TRUE(usart.enable(24'000'000, 115'200));
  EXPECT_EQ(regs.BRR, 208u);
  EXPECT_EQ(regs.CR1, usart::kCr1Ue | usart::kCr1Te | usart::kCr1Re | usart::kCr1RxneIe);
  EXPECT_EQ(regs.CR1 & usart::kCr1TxeIe, 0u);  // QEMU never raises TXE: no interrupt for it
  EXPECT_EQ(regs.CR2, 0u);
  EXPECT_EQ(regs.CR3, 0u);
  // The divisor at QEMU's fixed 24 MHz: round(f / baud), down to f / 16.
  for (const auto& [baud, brr] : {std::pair{9'600u, 2500u}, {1'500'000u, 16u}, {921'600u, 26u}}) {
    UsartRegs r{};
    QemuUsart u(r);
    ASSERT_TRUE(u.enable(24'000'000, baud)) << baud;
    EXPECT_EQ(r.BRR, brr) << baud;
  }
}

TEST(QemuUsart, AnUnreachableRateLeavesTheUartOff) {
  // Above f/16, below f/0xFFFF, none, and 1.455 Mbaud: the nearest divisor,
  // 16, gives 1.5 Mbaud, 3.1 % off.
  for (std::uint32_t baud : {2'000'000u, 300u, 0u, 1'455'000u}) {
    UsartRegs regs{};
    regs.CR1 = usart::kCr1Ue;
    QemuUsart usart(regs);
    EXPECT_FALSE(usart.enable(24'000'000, baud)) << baud;
    EXPECT_EQ(regs.CR1, 0u) << baud;
  }
  UsartRegs regs{};
  QemuUsart usart(regs);
  EXPECT_TRUE(usart.enable(24'000'000, 1'200'000));
  EXPECT_EQ(regs.BRR, 20u);
}

TEST(QemuUsart, WritesPollTxeAndGiveUpOnAWedgedTransmitter) {
  UsartRegs regs{};
  QemuUsart usart(regs);
  regs.SR = usart::kSrTxe | usart::kSrTc;
  const std::uint8_t bytes[] = {0x00, 0x42, 0x7F};
  usart.write(bytes, sizeof bytes);
  EXPECT_EQ(regs.DR, 0x7Fu);  // the last one written
  EXPECT_EQ(usart.counters().bytes_out, 3u);
  regs.SR = 0;  // TXE never comes
  regs.DR = 0;
  usart.write(bytes, sizeof bytes);
  EXPECT_EQ(regs.DR, 0u);
  EXPECT_EQ(usart.counters().bytes_out, 3u);
  EXPECT_EQ(usart.counters().tx_timeouts, 1u);  // once per write, the rest dropped
}

TEST(QemuUsart, TheReceiveInterruptFillsTheRingInOrder) {
  UsartRegs regs{};
  QemuUsart usart(regs);
  EXPECT_TRUE(usart.rx_empty());
  for (std::uint32_t b : {0x10u, 0x00u, 0xFFu}) {
    regs.SR = usart::kSrRxne;
    regs.DR = b;
    usart.on_interrupt();
  }
  regs.SR = 0;  // a spurious interrupt takes nothing
  regs.DR = 0x55;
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
  UsartRegs regs{};
  QemuUsart usart(regs);
  regs.SR = usart::kSrRxne | usart::kSrOre;  // an overrun: this byte still goes in
  regs.DR = 0;
  usart.on_interrupt();
  EXPECT_EQ(usart.counters().rx_errors, 1u);
  // 4 more than the ring holds (kRxBytes − 1).
  for (std::size_t i = 1; i < QemuUsart::kRxBytes + 3; ++i) {
    regs.SR = usart::kSrRxne;
    regs.DR = static_cast<std::uint32_t>(i & 0xFF);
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
