#include "ropegrip/firmware/ports/stm32f103/clock.hpp"

#include <gtest/gtest.h>

#include "fake_chip.hpp"

namespace ropegrip::firmware::stm32f103 {
namespace {

using testing::FakeChip;

TEST(ClockTree, BluePillAt72MHz) {
  const ClockTree t = compute_clock_tree(kClockHse72);
  ASSERT_EQ(t.status, ClockStatus::kOk);
  EXPECT_EQ(t.sysclk_hz, 72'000'000u);
  EXPECT_EQ(t.hclk_hz, 72'000'000u);
  EXPECT_EQ(t.pclk1_hz, 36'000'000u);
  EXPECT_EQ(t.pclk2_hz, 72'000'000u);
  EXPECT_EQ(t.tim1_hz, 72'000'000u);
  EXPECT_EQ(t.tim2_hz, 72'000'000u);  // APB1 divided: its timers run at 2 × PCLK1
  EXPECT_EQ(t.adc_hz, 12'000'000u);
  EXPECT_EQ(t.usb_hz, 48'000'000u);
  EXPECT_EQ(t.flash_latency, 2);
  // PLLMUL ×9 (0111), PLLSRC = HSE, PPRE1 /2 (100), ADCPRE /6 (10): the
  // reference manual's (and CubeF1's) 72 MHz value.
  EXPECT_EQ(t.cfgr, 0x001D'8400u);
  EXPECT_EQ(t.sw, rcc::kSwPll);
}

TEST(ClockTree, HsiFallbacks) {
  const ClockTree t64 = compute_clock_tree(kClockHsi64);
  ASSERT_EQ(t64.status, ClockStatus::kOk);
  EXPECT_EQ(t64.sysclk_hz, 64'000'000u);  // HSI/2 × 16
  EXPECT_EQ(t64.pclk1_hz, 32'000'000u);
  EXPECT_EQ(t64.flash_latency, 2);
  EXPECT_EQ(t64.cfgr & rcc::kCfgrPllSrc, 0u);
  EXPECT_EQ(t64.cfgr >> rcc::kCfgrPllMulShift & 0xF, 14u);
  const ClockTree t8 = compute_clock_tree(kClockHsi8);
  ASSERT_EQ(t8.status, ClockStatus::kOk);
  EXPECT_EQ(t8.sysclk_hz, 8'000'000u);
  EXPECT_EQ(t8.flash_latency, 0);
  EXPECT_EQ(t8.sw, rcc::kSwHsi);
}

TEST(ClockTree, LatencySteps) {
  ClockConfig c = kClockHse72;
  c.pll_mul = 3;  // 24 MHz
  c.apb1_div = 1;
  EXPECT_EQ(compute_clock_tree(c).flash_latency, 0);
  c.pll_mul = 6;  // 48 MHz
  c.apb1_div = 2;
  EXPECT_EQ(compute_clock_tree(c).flash_latency, 1);
  c.pll_mul = 7;  // 56 MHz
  EXPECT_EQ(compute_clock_tree(c).flash_latency, 2);
}

TEST(ClockTree, RefusesWhatTheChipCannotDo) {
  ClockConfig c = kClockHse72;
  c.pll_mul = 10;  // 80 MHz
  EXPECT_EQ(compute_clock_tree(c).status, ClockStatus::kSysclkTooHigh);
  c = kClockHse72;
  c.pll_mul = 17;
  EXPECT_EQ(compute_clock_tree(c).status, ClockStatus::kBadPllMul);
  c = kClockHse72;
  c.apb1_div = 1;  // PCLK1 72 MHz
  EXPECT_EQ(compute_clock_tree(c).status, ClockStatus::kPclk1TooHigh);
  c = kClockHse72;
  c.adc_div = 4;  // 18 MHz
  EXPECT_EQ(compute_clock_tree(c).status, ClockStatus::kAdcTooHigh);
  c = kClockHse72;
  c.ahb_div = 3;
  EXPECT_EQ(compute_clock_tree(c).status, ClockStatus::kBadDivider);
  c = kClockHse72;
  c.source_hz = 3'000'000;
  EXPECT_EQ(compute_clock_tree(c).status, ClockStatus::kBadSource);
  c = kClockHsi64;
  c.source_hz = 16'000'000;
  EXPECT_EQ(compute_clock_tree(c).status, ClockStatus::kBadSource);
  // And at compile time.
  static_assert(
      compute_clock_tree(ClockConfig{ClockSource::kHse, 8'000'000, true, 9, 1, 1, 1, 6}).status ==
      ClockStatus::kPclk1TooHigh);
}

TEST(ConfigureClocks, SwitchesToThePll) {
  FakeChip chip;
  chip.rcc.CR = rcc::kCrHsiOn | rcc::kCrHsiRdy;  // reset state
  chip.flash.ACR = 0x30;                         // reset: prefetch on, latency 0
  ASSERT_EQ(configure_clocks(chip.rcc, chip.flash, kTreeHse72), ClockStatus::kOk);
  EXPECT_EQ(chip.rcc.CR & (rcc::kCrHseOn | rcc::kCrHseRdy | rcc::kCrPllOn | rcc::kCrPllRdy),
            rcc::kCrHseOn | rcc::kCrHseRdy | rcc::kCrPllOn | rcc::kCrPllRdy);
  EXPECT_NE(chip.rcc.CR & rcc::kCrHsiOn, 0u);  // kept for the flash interface
  EXPECT_EQ(chip.rcc.CR & rcc::kCrHseByp, 0u);
  EXPECT_EQ(chip.rcc.CFGR, 0x001D'8400u | rcc::kSwPll | rcc::kSwPll << rcc::kCfgrSwsShift);
  EXPECT_EQ(chip.flash.ACR & flash::kAcrLatencyMask, 2u);
  EXPECT_NE(chip.flash.ACR & flash::kAcrPrftbe, 0u);
}

TEST(ConfigureClocks, WarmStartOnThePllGoesThroughHsi) {
  FakeChip chip;
  chip.rcc.CR = rcc::kCrHsiOn | rcc::kCrHsiRdy | rcc::kCrHseOn | rcc::kCrHseRdy | rcc::kCrPllOn |
                rcc::kCrPllRdy;
  chip.rcc.CFGR = 0x0015'0000u | rcc::kSwPll | rcc::kSwPll << rcc::kCfgrSwsShift;  // ×7
  ASSERT_EQ(configure_clocks(chip.rcc, chip.flash, kTreeHse72), ClockStatus::kOk);
  EXPECT_EQ(chip.rcc.CFGR, 0x001D'8400u | rcc::kSwPll | rcc::kSwPll << rcc::kCfgrSwsShift);
}

TEST(ConfigureClocks, DeadCrystalFallsBackToHsi) {
  FakeChip chip;
  chip.hse_works = false;
  chip.rcc.CR = rcc::kCrHsiOn | rcc::kCrHsiRdy;
  EXPECT_EQ(configure_clocks(chip.rcc, chip.flash, kTreeHse72), ClockStatus::kHseTimeout);
  EXPECT_EQ(chip.rcc.CR & (rcc::kCrHseOn | rcc::kCrPllOn), 0u);
  EXPECT_EQ(chip.rcc.CFGR & (rcc::kCfgrSwMask | rcc::kCfgrSwsMask), 0u);  // on HSI
  EXPECT_EQ(chip.flash.ACR & flash::kAcrLatencyMask, 0u);
  // The HSI tree then works.
  EXPECT_EQ(configure_clocks(chip.rcc, chip.flash, compute_clock_tree(kClockHsi64)),
            ClockStatus::kOk);
  EXPECT_EQ(chip.rcc.CFGR & rcc::kCfgrSwsMask, rcc::kSwPll << rcc::kCfgrSwsShift);
  EXPECT_EQ(chip.rcc.CR & rcc::kCrHseOn, 0u);
}

TEST(ConfigureClocks, PllThatNeverLocks) {
  FakeChip chip;
  chip.pll_locks = false;
  chip.rcc.CR = rcc::kCrHsiOn | rcc::kCrHsiRdy;
  EXPECT_EQ(configure_clocks(chip.rcc, chip.flash, kTreeHse72), ClockStatus::kPllTimeout);
  EXPECT_EQ(chip.rcc.CFGR & rcc::kCfgrSwsMask, 0u);
  EXPECT_EQ(chip.rcc.CR & rcc::kCrPllOn, 0u);
}

TEST(ConfigureClocks, RefusesABadTree) {
  FakeChip chip;
  ClockConfig c = kClockHse72;
  c.pll_mul = 12;
  EXPECT_EQ(configure_clocks(chip.rcc, chip.flash, compute_clock_tree(c)),
            ClockStatus::kSysclkTooHigh);
  EXPECT_EQ(chip.rcc.CR, 0u);  // untouched
}

TEST(PeripheralClocks, EnablesWhatThePortUses) {
  FakeChip chip;
  enable_peripheral_clocks(chip.rcc);
  EXPECT_EQ(chip.rcc.AHBENR, rcc::kAhbDma1);
  EXPECT_EQ(chip.rcc.APB2ENR, 0x4A1Du);  // USART1, TIM1, ADC1, GPIOC/B/A, AFIO
  EXPECT_EQ(chip.rcc.APB1ENR, 0x3u);     // TIM3, TIM2
}

TEST(ResetCause, ReadsAndClearsTheFlags) {
  FakeChip chip;
  chip.rcc.CSR = rcc::kCsrIwdgRstf | rcc::kCsrPinRstf | rcc::kCsrLsiOn;
  const ResetCause c = read_and_clear_reset_cause(chip.rcc);
  EXPECT_TRUE(c.independent_watchdog);
  EXPECT_TRUE(c.pin);
  EXPECT_FALSE(c.power_on);
  EXPECT_FALSE(c.software);
  EXPECT_NE(chip.rcc.CSR & rcc::kCsrRmvf, 0u);
  EXPECT_NE(chip.rcc.CSR & rcc::kCsrLsiOn, 0u);  // read-modify-write keeps the LSI
  chip.rcc.CSR = rcc::kCsrPorRstf | rcc::kCsrPinRstf;
  EXPECT_FALSE(read_and_clear_reset_cause(chip.rcc).independent_watchdog);
}

TEST(SysTick, ReloadForTheControlTick) {
  EXPECT_EQ(compute_systick(72'000'000, 1000).reload, 71'999u);
  EXPECT_EQ(compute_systick(8'000'000, 1000).reload, 7'999u);
  EXPECT_FALSE(compute_systick(72'000'000, 1).ok);     // 72 M counts > 2^24
  EXPECT_FALSE(compute_systick(72'000'001, 1000).ok);  // not a whole number of cycles
  EXPECT_FALSE(compute_systick(72'000'000, 0).ok);
  FakeChip chip;
  ASSERT_TRUE(start_systick(chip.systick, 72'000'000, 1000));
  EXPECT_EQ(chip.systick.LOAD, 71'999u);
  EXPECT_EQ(chip.systick.VAL, 0u);
  EXPECT_EQ(chip.systick.CTRL, 7u);  // HCLK, interrupt, enabled
  EXPECT_FALSE(start_systick(chip.systick, 72'000'000, 7));
}

}  // namespace
}  // namespace ropegrip::firmware::stm32f103
