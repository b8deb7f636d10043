#include <gtest/gtest.h>

#include <cstdint>

#include "fake_chip.hpp"
#include "ropegrip/firmware/ports/stm32f103/adc.hpp"
#include "ropegrip/firmware/ports/stm32f103/board.hpp"
#include "ropegrip/firmware/ports/stm32f103/iwdg.hpp"
#include "ropegrip/firmware/ports/stm32f103/micros.hpp"
#include "ropegrip/firmware/ports/stm32f103/nvic.hpp"

namespace ropegrip::firmware::stm32f103 {
namespace {

using testing::FakeChip;

// ---- ADC -------------------------------------------------------------------

TEST(AdcSequence, ThreeAngleSensors) {
  const std::uint8_t channels[] = {0, 1, 2};
  const AdcSequence s = compute_adc_sequence(channels, 3, SampleTime::k239_5);
  ASSERT_EQ(s.status, AdcStatus::kOk);
  EXPECT_EQ(s.smpr2, 0x1FFu);  // SMP0..2 = 111
  EXPECT_EQ(s.smpr1, 0u);
  EXPECT_EQ(s.sqr3, 0u | 1u << 5 | 2u << 10);  // SQ1 = 0, SQ2 = 1, SQ3 = 2
  EXPECT_EQ(s.sqr2, 0u);
  EXPECT_EQ(s.sqr1, 2u << 20);  // L = 3 − 1
  EXPECT_EQ(s.length, 3);
  static_assert(board::kAdcSequence.sqr3 == 0x820);
}

TEST(AdcSequence, LongSequencesAndHighChannels) {
  const std::uint8_t channels[] = {16, 17, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13};
  const AdcSequence s = compute_adc_sequence(channels, 13, SampleTime::k7_5);
  ASSERT_EQ(s.status, AdcStatus::kOk);
  EXPECT_EQ(s.smpr1 >> 18 & 7, 1u);  // channel 16 (temperature sensor)
  EXPECT_EQ(s.smpr1 >> 21 & 7, 1u);  // channel 17 (Vrefint)
  EXPECT_EQ(s.sqr3 & 0x1F, 16u);
  EXPECT_EQ(s.sqr2 & 0x1F, 7u);        // SQ7
  EXPECT_EQ(s.sqr1 & 0x1F, 13u);       // SQ13
  EXPECT_EQ(s.sqr1 >> 20 & 0xF, 12u);  // L = 13 − 1
  const std::uint8_t bad[] = {18};
  EXPECT_EQ(compute_adc_sequence(bad, 1, SampleTime::k1_5).status, AdcStatus::kBadSequence);
  EXPECT_EQ(compute_adc_sequence(bad, 0, SampleTime::k1_5).status, AdcStatus::kBadSequence);
  const std::uint8_t many[17] = {};
  EXPECT_EQ(compute_adc_sequence(many, 17, SampleTime::k1_5).status, AdcStatus::kBadSequence);
}

TEST(AdcSequence, ConversionTime) {
  EXPECT_EQ(conversion_half_cycles(SampleTime::k1_5), 28u);     // 14 cycles: 1 µs at 14 MHz
  EXPECT_EQ(conversion_half_cycles(SampleTime::k239_5), 504u);  // 252 cycles: 21 µs at 12 MHz
}

TEST(AdcScanner, CalibratesThenScansIntoTheDmaBuffer) {
  FakeChip chip;
  AdcScanner adc(chip.adc, chip.dma.channel[0]);
  volatile std::uint16_t buffer[24] = {};
  ASSERT_EQ(adc.start(board::kAdcSequence, buffer, 24, 0x4001'244C, 0x2000'1000), AdcStatus::kOk);
  EXPECT_GE(chip.spins, 1);  // t_STAB after power-up
  EXPECT_EQ(chip.adc.CR1, adc::kCr1Scan);
  EXPECT_EQ(chip.adc.CR2, adc::kCr2Adon | adc::kCr2Cont | adc::kCr2Dma | 7u << 17 |
                              adc::kCr2ExtTrig | adc::kCr2SwStart);
  EXPECT_EQ(chip.adc.SMPR2, 0x1FFu);
  EXPECT_EQ(chip.adc.SQR1, 2u << 20);
  EXPECT_EQ(chip.adc.SQR3, 0x820u);
  const DmaChannelRegs& dma = chip.dma.channel[0];
  EXPECT_EQ(dma.CPAR, 0x4001'244Cu);  // ADC1_DR
  EXPECT_EQ(dma.CMAR, 0x2000'1000u);
  EXPECT_EQ(dma.CNDTR, 24u);
  // Peripheral → memory, circular, memory increment, 16/16 bit, high priority.
  EXPECT_EQ(dma.CCR, 0x25A1u);
  EXPECT_TRUE(adc.running());
}

TEST(AdcScanner, MeanOfTheScans) {
  FakeChip chip;
  AdcScanner adc(chip.adc, chip.dma.channel[0]);
  volatile std::uint16_t buffer[6] = {};
  ASSERT_EQ(adc.start(board::kAdcSequence, buffer, 6, 0, 0), AdcStatus::kOk);
  // Two scans of three channels, as the DMA leaves them.
  const std::uint16_t samples[6] = {100, 2000, 4095, 101, 2003, 4095};
  for (int i = 0; i < 6; ++i) buffer[i] = samples[i];
  std::uint16_t out[3] = {};
  adc.read_mean(out, 3);
  EXPECT_EQ(out[0], 101);   // 100.5 rounds up
  EXPECT_EQ(out[1], 2002);  // 2001.5
  EXPECT_EQ(out[2], 4095);
}

TEST(AdcScanner, RefusesAndReportsFailures) {
  FakeChip chip;
  AdcScanner adc(chip.adc, chip.dma.channel[0]);
  volatile std::uint16_t buffer[8] = {};
  EXPECT_EQ(adc.start(board::kAdcSequence, buffer, 8, 0, 0), AdcStatus::kBadSequence);  // 8 % 3
  chip.adc_calibrates = false;
  EXPECT_EQ(adc.start(board::kAdcSequence, buffer, 6, 0, 0), AdcStatus::kCalibrationTimeout);
  EXPECT_FALSE(adc.running());
  // No scan: a code above any table's modulus, so the core faults.
  std::uint16_t out[3] = {};
  adc.read_mean(out, 3);
  EXPECT_EQ(out[0], AdcScanner::kNoReading);
  EXPECT_EQ(out[2], AdcScanner::kNoReading);
}

// ---- IWDG ------------------------------------------------------------------

TEST(Iwdg, PrescalerAndReloadForATimeout) {
  const IwdgSetup board_wd = compute_iwdg(250'000);
  ASSERT_EQ(board_wd.status, IwdgStatus::kOk);
  EXPECT_EQ(board_wd.pr, 0);  // /4: 10 counts a ms
  EXPECT_EQ(board_wd.rlr, 2499);
  EXPECT_EQ(board_wd.nominal_us, 250'000u);
  EXPECT_EQ(board_wd.shortest_us, 166'666u);  // LSI at 60 kHz
  EXPECT_EQ(board_wd.longest_us, 333'333u);   // LSI at 30 kHz
  const IwdgSetup one_s = compute_iwdg(1'000'000);
  EXPECT_EQ(one_s.pr, 2);  // /16
  EXPECT_EQ(one_s.rlr, 2499);
  const IwdgSetup longest = compute_iwdg(26'000'000);
  EXPECT_EQ(longest.status, IwdgStatus::kOk);
  EXPECT_EQ(longest.pr, 6);  // /256
  EXPECT_EQ(longest.rlr, 4062);
  EXPECT_EQ(compute_iwdg(30'000'000).status, IwdgStatus::kTooLong);  // > 26.2 s
  EXPECT_EQ(compute_iwdg(10).status, IwdgStatus::kTooShort);
  static_assert(compute_iwdg(250'000).rlr == 2499);
}

TEST(Iwdg, StartSequence) {
  FakeChip chip;
  ASSERT_EQ(start_iwdg(chip.iwdg, board::kWatchdog), IwdgStatus::kOk);
  EXPECT_EQ(chip.iwdg.PR, 0u);
  EXPECT_EQ(chip.iwdg.RLR, 2499u);
  EXPECT_EQ(chip.iwdg.KR, iwdg::kKeyReload);  // the last key: reload (and relock)
  chip.iwdg.KR = 0;
  kick_iwdg(chip.iwdg);
  EXPECT_EQ(chip.iwdg.KR, 0xAAAAu);
  chip.iwdg.SR = iwdg::kSrPvu;  // stuck: never crosses into the LSI domain
  EXPECT_EQ(start_iwdg(chip.iwdg, board::kWatchdog), IwdgStatus::kUpdateTimeout);
  EXPECT_EQ(chip.iwdg.KR, iwdg::kKeyReload);  // still running, still kicked
}

// ---- Microsecond clock ---------------------------------------------------

TEST(Micros, Prescaler) {
  EXPECT_EQ(micros_prescaler(72'000'000), 71);
  EXPECT_EQ(micros_prescaler(64'000'000), 63);
  EXPECT_EQ(micros_prescaler(8'000'000), 7);
  EXPECT_EQ(micros_prescaler(12'500'000), -1);
  EXPECT_EQ(micros_prescaler(500'000), -1);
}

TEST(Micros, ChainsTim2IntoTim3) {
  FakeChip chip;
  MicrosClock clock(chip.tim2, chip.tim3);
  ASSERT_TRUE(clock.start(72'000'000));
  EXPECT_EQ(chip.tim2.PSC, 71u);
  EXPECT_EQ(chip.tim2.ARR, 0xFFFFu);
  EXPECT_EQ(chip.tim2.CR2, 0x20u);  // MMS = 010: TRGO on update
  EXPECT_EQ(chip.tim2.CR1, tim::kCr1Cen);
  EXPECT_EQ(chip.tim3.SMCR, 0x17u);  // TS = 001 (ITR1 = TIM2), SMS = 111 (external clock 1)
  EXPECT_EQ(chip.tim3.CR1, tim::kCr1Cen);
  EXPECT_FALSE(clock.start(12'500'000));
}

TEST(Micros, ReadsHighAndLowConsistently) {
  FakeChip chip;
  MicrosClock clock(chip.tim2, chip.tim3);
  clock.start(72'000'000);
  chip.tim3.CNT = 3;
  chip.tim2.CNT = 1234;
  EXPECT_EQ(clock.now(), 3u << 16 | 1234u);
  chip.tim3.CNT = 0xFFFF;
  chip.tim2.CNT = 0xFFFF;
  EXPECT_EQ(clock.now(), 0xFFFF'FFFFu);
  // Low just wrapped: the clock waits for the next microsecond (the fake
  // advances TIM2 while polled) rather than trust TIM3 yet.
  chip.tim3.CNT = 4;
  chip.tim2.CNT = 0;
  const int waits = chip.waits;
  EXPECT_EQ(clock.now(), 4u << 16 | 1u);
  EXPECT_EQ(chip.waits, waits + 1);
}

// ---- NVIC -----------------------------------------------------------------

TEST(Nvic, EnableAndPriorities) {
  FakeChip chip;
  nvic_enable(chip.nvic, irq::kUsart1);
  EXPECT_EQ(chip.nvic.ISER[1], 1u << 5);  // IRQ 37
  nvic_set_priority(chip.nvic, irq::kUsart1, 0x40);
  EXPECT_EQ(chip.nvic.IP[37], 0x40);
  chip.scb.SHPR3 = 0x0012'3456;
  set_systick_priority(chip.scb, 0x80);
  EXPECT_EQ(chip.scb.SHPR3, 0x8012'3456u);
}

}  // namespace
}  // namespace ropegrip::firmware::stm32f103
