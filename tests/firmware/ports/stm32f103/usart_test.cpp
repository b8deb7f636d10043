#include "ropegrip/firmware/ports/stm32f103/usart.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "fake_chip.hpp"
#include "ropegrip/firmware/ports/stm32f103/byte_ring.hpp"
#include "ropegrip/firmware/ports/stm32f103/gpio.hpp"

namespace ropegrip::firmware::stm32f103 {
namespace {

using testing::FakeChip;

TEST(Gpio, ConfigNibbles) {
  EXPECT_EQ(pin_config_bits(PinMode::kAnalog), 0x0u);
  EXPECT_EQ(pin_config_bits(PinMode::kInputFloating), 0x4u);  // the reset state
  EXPECT_EQ(pin_config_bits(PinMode::kInputPullUp), 0x8u);
  EXPECT_EQ(pin_config_bits(PinMode::kOutput2MHz), 0x2u);
  EXPECT_EQ(pin_config_bits(PinMode::kAltOutput50MHz), 0xBu);
}

TEST(Gpio, ConfigurePinTouchesOnlyItsField) {
  FakeChip chip;
  chip.gpioa.CRL = 0x4444'4444u;  // reset value: all floating inputs
  chip.gpioa.CRH = 0x4444'4444u;
  configure_pin(chip.gpioa, 8, PinMode::kAltOutput50MHz);  // STEP
  configure_pin(chip.gpioa, 9, PinMode::kAltOutput50MHz);  // TX
  configure_pin(chip.gpioa, 1, PinMode::kAnalog);
  EXPECT_EQ(chip.gpioa.CRH, 0x4444'44BBu);
  EXPECT_EQ(chip.gpioa.CRL, 0x4444'4404u);
  configure_pin(chip.gpiob, 14, PinMode::kInputPullUp);
  EXPECT_EQ(chip.gpiob.CRH >> 24 & 0xF, 0x8u);
  EXPECT_EQ(chip.gpiob.BSRR, 1u << 14);  // ODR = 1: pull-up
  configure_pin(chip.gpiob, 15, PinMode::kInputPullDown);
  EXPECT_EQ(chip.gpiob.BSRR, 1u << 31);  // ODR = 0: pull-down
}

TEST(Gpio, SetResetAndRead) {
  FakeChip chip;
  write_pin(chip.gpiob, 13, true);
  EXPECT_EQ(chip.gpiob.BSRR, 1u << 13);
  write_pin(chip.gpiob, 13, false);
  EXPECT_EQ(chip.gpiob.BSRR, 1u << 29);
  chip.gpiob.IDR = 1u << 14;
  EXPECT_TRUE(read_pin(chip.gpiob, 14));
  EXPECT_FALSE(read_pin(chip.gpiob, 12));
}

TEST(Baud, At72MHz) {
  const BaudSetup b115 = compute_baud(72'000'000, 115'200);
  ASSERT_EQ(b115.status, BaudStatus::kOk);
  EXPECT_EQ(b115.brr, 0x271u);  // USARTDIV 39.0625: mantissa 39, fraction 1
  EXPECT_EQ(b115.actual_baud, 115'200u);
  EXPECT_EQ(b115.error_ppm, 0);
  const BaudSetup b921 = compute_baud(72'000'000, 921'600);
  ASSERT_EQ(b921.status, BaudStatus::kOk);
  EXPECT_EQ(b921.brr, 0x4Eu);  // USARTDIV 4.875: mantissa 4, fraction 14
  EXPECT_EQ(b921.brr >> 4, 4u);
  EXPECT_EQ(b921.brr & 0xF, 14u);
  EXPECT_EQ(b921.actual_baud, 923'077u);
  EXPECT_NEAR(b921.error_ppm, 1602, 1);  // +0.16 %
  static_assert(compute_baud(72'000'000, 921'600).status == BaudStatus::kOk);
}

TEST(Baud, OtherClocks) {
  const BaudSetup apb1 = compute_baud(36'000'000, 115'200);  // USART2/3 on APB1
  EXPECT_EQ(apb1.status, BaudStatus::kOk);
  EXPECT_EQ(apb1.brr, 313u);  // 19.5625
  EXPECT_NEAR(apb1.error_ppm, -1597, 1);
  const BaudSetup hsi = compute_baud(8'000'000, 115'200);
  EXPECT_EQ(hsi.status, BaudStatus::kOk);
  EXPECT_EQ(hsi.brr, 69u);
  EXPECT_NEAR(hsi.error_ppm, 6441, 1);
}

TEST(Baud, Refusals) {
  EXPECT_EQ(compute_baud(8'000'000, 921'600).status, BaudStatus::kTooFast);  // USARTDIV < 1
  EXPECT_EQ(compute_baud(72'000'000, 1'000).status, BaudStatus::kTooSlow);   // BRR > 0xFFFF
  EXPECT_EQ(compute_baud(72'000'000, 0).status, BaudStatus::kZero);
  // 8 MHz / 460800 = 17.36: the nearest divisor (17) is 2.1 % fast.
  const BaudSetup coarse = compute_baud(8'000'000, 460'800);
  EXPECT_EQ(coarse.status, BaudStatus::kTooCoarse);
  EXPECT_GT(coarse.error_ppm, 20'000);
  // A tighter tolerance refuses what the default accepts.
  EXPECT_EQ(compute_baud(8'000'000, 115'200, 5'000).status, BaudStatus::kTooCoarse);
  static_assert(compute_baud(8'000'000, 460'800).status == BaudStatus::kTooCoarse);
}

TEST(ByteRing, FifoWithCapacityNMinusOne) {
  ByteRing<8> ring;
  EXPECT_TRUE(ring.empty());
  EXPECT_EQ(ring.free_space(), 7u);
  for (std::uint8_t i = 0; i < 7; ++i) EXPECT_TRUE(ring.push(i));
  EXPECT_FALSE(ring.push(99));
  EXPECT_EQ(ring.size(), 7u);
  std::uint8_t b = 0;
  for (std::uint8_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(ring.pop(&b));
    EXPECT_EQ(b, i);
  }
  for (std::uint8_t i = 10; i < 15; ++i) EXPECT_TRUE(ring.push(i));  // wraps
  EXPECT_EQ(ring.size(), 7u);
  const std::uint8_t expected[] = {5, 6, 10, 11, 12, 13, 14};
  for (const std::uint8_t e : expected) {
    ASSERT_TRUE(ring.pop(&b));
    EXPECT_EQ(b, e);
  }
  EXPECT_FALSE(ring.pop(&b));
}

TEST(UsartPort, Configures8N1WithReceiveInterrupt) {
  FakeChip chip;
  UsartPort port(chip.usart);
  ASSERT_EQ(port.configure(72'000'000, 921'600), BaudStatus::kOk);
  EXPECT_EQ(chip.usart.BRR, 0x4Eu);
  EXPECT_EQ(chip.usart.CR1, usart::kCr1Ue | usart::kCr1Te | usart::kCr1Re | usart::kCr1RxneIe);
  EXPECT_EQ(chip.usart.CR2, 0u);
  EXPECT_EQ(chip.usart.CR3, 0u);
  UsartPort other(chip.usart);
  chip.usart.BRR = 0x1234;
  EXPECT_EQ(other.configure(8'000'000, 921'600), BaudStatus::kTooFast);
  EXPECT_EQ(chip.usart.BRR, 0x1234u);  // untouched
}

TEST(UsartPort, ReceivesInTheInterrupt) {
  FakeChip chip;
  UsartPort port(chip.usart);
  port.configure(72'000'000, 921'600);
  std::uint8_t b = 0;
  EXPECT_FALSE(port.read_byte(&b));
  for (const std::uint8_t byte : {0x00, 0x42, 0xFF}) {
    chip.usart.SR = usart::kSrRxne;
    chip.usart.DR = byte;
    port.on_interrupt();
  }
  EXPECT_TRUE(port.rx_pending());
  for (const std::uint8_t byte : {0x00, 0x42, 0xFF}) {
    ASSERT_TRUE(port.read_byte(&b));
    EXPECT_EQ(b, byte);
  }
  EXPECT_FALSE(port.read_byte(&b));
  // An overrun: the byte in DR still counts, the lost one is counted.
  chip.usart.SR = usart::kSrRxne | usart::kSrOre;
  chip.usart.DR = 7;
  port.on_interrupt();
  EXPECT_EQ(port.counters().rx_overruns, 1u);
  ASSERT_TRUE(port.read_byte(&b));
  EXPECT_EQ(b, 7);
  // A framing error goes in (the frame CRC decides) and is counted.
  chip.usart.SR = usart::kSrRxne | usart::kSrFe;
  port.on_interrupt();
  EXPECT_EQ(port.counters().rx_errors, 1u);
}

TEST(UsartPort, CountsReceiveOverflow) {
  FakeChip chip;
  UsartPort port(chip.usart);
  chip.usart.SR = usart::kSrRxne;
  chip.usart.DR = 1;
  for (std::size_t i = 0; i < UsartPort::kRxBytes + 9; ++i) port.on_interrupt();
  EXPECT_EQ(port.counters().rx_overflows, 10u);  // capacity kRxBytes − 1
}

TEST(UsartPort, TransmitsFromTheInterrupt) {
  FakeChip chip;
  UsartPort port(chip.usart);
  port.configure(72'000'000, 921'600);
  const std::uint8_t frame[] = {0x00, 0x11, 0x22, 0x00};
  port.write(frame, sizeof frame);
  EXPECT_NE(chip.usart.CR1 & usart::kCr1TxeIe, 0u);
  std::vector<std::uint8_t> sent;
  for (int i = 0; i < 10 && (chip.usart.CR1 & usart::kCr1TxeIe) != 0; ++i) {
    chip.usart.SR = usart::kSrTxe;
    chip.usart.DR = FakeChip::kNoByte;
    port.on_interrupt();
    if (chip.usart.DR != FakeChip::kNoByte)
      sent.push_back(static_cast<std::uint8_t>(chip.usart.DR));
  }
  EXPECT_EQ(sent, std::vector<std::uint8_t>(frame, frame + sizeof frame));
  EXPECT_EQ(chip.usart.CR1 & usart::kCr1TxeIe, 0u);  // empty: interrupt off
  EXPECT_TRUE(port.tx_idle());
  // TXE without TXEIE (a receive interrupt) sends nothing.
  port.write(frame, 1);
  chip.usart.CR1 = chip.usart.CR1 & ~usart::kCr1TxeIe;
  chip.usart.DR = FakeChip::kNoByte;
  port.on_interrupt();
  EXPECT_EQ(chip.usart.DR, FakeChip::kNoByte);
}

TEST(UsartPort, DropsAWholeFrameWhenFull) {
  FakeChip chip;
  UsartPort port(chip.usart);
  std::vector<std::uint8_t> big(UsartPort::kTxBytes - 10, 0x55);
  port.write(big.data(), big.size());
  EXPECT_EQ(port.counters().tx_dropped, 0u);
  const std::uint8_t frame[20] = {};
  port.write(frame, sizeof frame);  // 20 > the 9 left
  EXPECT_EQ(port.counters().tx_dropped, 1u);
  port.write(frame, 9);
  EXPECT_EQ(port.counters().tx_dropped, 1u);
}

TEST(UsartPort, DrainsByPolling) {
  FakeChip chip;
  UsartPort port(chip.usart);
  port.configure(72'000'000, 115'200);
  const std::uint8_t text[] = {'r', 'e', 'a', 'd', 'y'};
  port.write(text, sizeof text);
  ASSERT_TRUE(port.drain_polling(1000));
  EXPECT_EQ(chip.usart_sent, std::vector<std::uint8_t>(text, text + sizeof text));
  EXPECT_EQ(chip.usart.CR1 & usart::kCr1TxeIe, 0u);
}

}  // namespace
}  // namespace ropegrip::firmware::stm32f103
