#include "ropegrip/firmware/ports/stm32f103/step_timer.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "fake_chip.hpp"
#include "ropegrip/firmware/ports/stm32f103/board.hpp"

namespace ropegrip::firmware::stm32f103 {
namespace {

using testing::FakeChip;

constexpr std::uint32_t kTimerHz = 72'000'000;
constexpr std::uint32_t kPulseCounts = 180;  // 2.5 µs at 72 MHz

// What TIM1 channel 1 does with these registers (RM0008 §14.3: PWM mode 2,
// up-counting, one-pulse mode, repetition counter): RCR + 1 periods of
// (PSC + 1)(ARR + 1) cycles, output high while CNT ≥ CCR1. The rising edges
// and the high time of each pulse, in timer-clock cycles from the start.
struct Waveform {
  std::vector<std::uint64_t> rising;
  std::vector<std::uint64_t> high_cycles;
  std::uint64_t duration = 0;
  bool high_at_end = false;
};

Waveform simulate(const TimRegs& tim) {
  Waveform w;
  const std::uint64_t div = tim.PSC + 1;
  bool high = false;
  std::uint64_t t = 0;
  for (std::uint32_t rep = 0; rep <= tim.RCR; ++rep) {
    for (std::uint32_t cnt = 0; cnt <= tim.ARR; ++cnt, t += div) {
      const bool now_high = cnt >= tim.CCR1;
      if (now_high && !high) {
        w.rising.push_back(t);
        w.high_cycles.push_back(0);
      }
      if (now_high) w.high_cycles.back() += div;
      high = now_high;
    }
  }
  w.duration = t;
  w.high_at_end = tim.CCR1 == 0;  // stopped at CNT = 0
  return w;
}

TEST(StepTiming, ForASteadyRate) {
  // 1 kHz: 72 000 cycles do not fit ARR, so /2: 36 000 ticks of 27.8 ns.
  const StepTiming slow = step_timing_for_rate(kTimerHz, 1000, 2500);
  ASSERT_EQ(slow.status, StepStatus::kOk);
  EXPECT_EQ(slow.psc, 1);
  EXPECT_EQ(slow.arr, 35'999);
  EXPECT_EQ(slow.ccr, 36'000 - 90);  // the pulse: the last 90 ticks = 2.5 µs
  EXPECT_EQ(slow.period_counts, 72'000u);
  EXPECT_EQ(slow.pulse_counts, 180u);
  // 8 kHz (the core's default top speed): no prescaler.
  const StepTiming fast = step_timing_for_rate(kTimerHz, 8000, 2500);
  ASSERT_EQ(fast.status, StepStatus::kOk);
  EXPECT_EQ(fast.psc, 0);
  EXPECT_EQ(fast.arr, 8'999);
  EXPECT_EQ(fast.ccr, 8'820);
  // 1 Hz: the largest prescaler this clock needs, still exact to 0.01 %.
  const StepTiming crawl = step_timing_for_rate(kTimerHz, 1, 2500);
  ASSERT_EQ(crawl.status, StepStatus::kOk);
  EXPECT_EQ(crawl.psc, 1098);
  EXPECT_EQ(crawl.arr, 65'513);
  EXPECT_NEAR(static_cast<double>(crawl.period_counts), 72e6, 72e6 * 1e-4);
  // 200 kHz: 360 cycles, exactly 2.5 µs high and 2.5 µs low; beyond, refused.
  EXPECT_EQ(step_timing_for_rate(kTimerHz, 200'000, 2500).status, StepStatus::kOk);
  EXPECT_EQ(step_timing_for_rate(kTimerHz, 250'000, 2500).status, StepStatus::kRateTooHigh);
  EXPECT_EQ(step_timing_for_rate(kTimerHz, 0, 2500).status, StepStatus::kZeroRate);
  static_assert(step_timing_for_rate(72'000'000, 8000, 2500).arr == 8999);
}

TEST(StepTiming, PulseWidthRoundsUp) {
  EXPECT_EQ(counts_for_ns(72'000'000, 2500), 180u);
  EXPECT_EQ(counts_for_ns(72'000'000, 1), 1u);
  EXPECT_EQ(counts_for_ns(8'000'000, 2500), 20u);
  // With a prescaler the pulse never shrinks below its width.
  const StepTiming t = step_timing_for_rate(kTimerHz, 500, 1000);  // 72 cycles, PSC 2
  ASSERT_EQ(t.status, StepStatus::kOk);
  EXPECT_EQ(t.psc, 2);
  EXPECT_GE(t.pulse_counts, 72u);
}

TEST(StepTiming, BurstsFitTheirWindow) {
  const std::uint32_t window = kTimerHz / 1'000'000 * 900;  // 900 µs
  for (std::uint32_t n = 1; n <= 150; ++n) {
    const StepTiming t = step_timing_for_burst(window, n, kPulseCounts);
    ASSERT_EQ(t.status, StepStatus::kOk) << n;
    EXPECT_LE(static_cast<std::uint64_t>(t.period_counts) * n, window) << n;
    // Even spacing lost to rounding: under one prescaled tick a step.
    EXPECT_GT(static_cast<std::uint64_t>(t.period_counts + t.psc + 1) * n, window) << n;
    EXPECT_GE(t.pulse_counts, kPulseCounts);
    EXPECT_LE(2 * t.pulse_counts, t.period_counts + t.psc + 1);
  }
  EXPECT_TRUE(step_config_ok(board::kStepConfig));
  StepConfig too_many = board::kStepConfig;
  too_many.max_pulses = 200;  // 4.5 µs periods cannot hold 2 × 2.5 µs
  EXPECT_FALSE(step_config_ok(too_many));
  too_many.max_pulses = 300;  // beyond the 8-bit repetition counter
  EXPECT_FALSE(step_config_ok(too_many));
  // On the 8 MHz fallback clock the board's bursts still fit.
  StepConfig slow = board::kStepConfig;
  slow.timer_hz = 8'000'000;
  EXPECT_TRUE(step_config_ok(slow));
}

class StepTimerTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(step.init(board::kStepConfig), StepStatus::kOk); }
  FakeChip chip;
  StepTimer step{chip.tim1, chip.gpiob, board::kDirPin};
};

TEST_F(StepTimerTest, InitLeavesTheOutputLowAndStopped) {
  EXPECT_EQ(chip.tim1.CR1, tim::kCr1Opm | tim::kCr1Urs);  // CEN = 0
  EXPECT_EQ(chip.tim1.CCMR1, 0x70u);                      // OC1M = 111: PWM mode 2, no preload
  EXPECT_EQ(chip.tim1.CCER, tim::kCcerCc1e);              // CH1 on, active high, CH1N off
  EXPECT_EQ(chip.tim1.BDTR, tim::kBdtrMoe);
  EXPECT_EQ(chip.tim1.DIER, 0u);
  EXPECT_EQ(chip.tim1.EGR, tim::kEgrUg);
  EXPECT_GT(chip.tim1.CCR1, 0u);  // CNT = 0 < CCR1: low
  EXPECT_EQ(step.position(), 0);
}

TEST_F(StepTimerTest, BurstOfEvenlySpacedPulses) {
  step.command(5);
  EXPECT_EQ(chip.gpiob.BSRR, 1u << board::kDirPin);  // DIR high: increasing
  EXPECT_EQ(chip.tim1.RCR, 4u);
  EXPECT_EQ(chip.tim1.CR1, tim::kCr1Opm | tim::kCr1Urs | tim::kCr1Cen);
  EXPECT_EQ(chip.tim1.EGR, tim::kEgrUg);
  EXPECT_EQ(step.position(), 5);
  const Waveform w = simulate(chip.tim1);
  ASSERT_EQ(w.rising.size(), 5u);
  EXPECT_LE(w.duration, 900u * 72);  // inside the 900 µs window
  const std::uint64_t period = w.rising[1] - w.rising[0];
  for (std::size_t i = 1; i < w.rising.size(); ++i)
    EXPECT_EQ(w.rising[i] - w.rising[i - 1], period);
  for (const std::uint64_t h : w.high_cycles) EXPECT_EQ(h, kPulseCounts);
  // The first edge leaves DIR (set just before) a whole period less a pulse.
  EXPECT_GE(w.rising[0], period - kPulseCounts);
  EXPECT_FALSE(w.high_at_end);
}

TEST_F(StepTimerTest, DirectionFollowsTheSignAndTheTailIsWaitedOut) {
  step.command(5);
  step.command(2);  // the fake's last burst still "runs": CEN set
  EXPECT_EQ(step.overruns(), 1u);
  EXPECT_EQ(chip.gpiob.BSRR, 1u << (board::kDirPin + 16));  // DIR low
  EXPECT_EQ(chip.tim1.RCR, 2u);
  EXPECT_EQ(step.position(), 2);
  EXPECT_EQ(simulate(chip.tim1).rising.size(), 3u);
}

TEST_F(StepTimerTest, NoChangeNoBurst) {
  step.command(3);
  chip.tim1.CR1 = tim::kCr1Opm | tim::kCr1Urs;  // finished
  chip.tim1.EGR = 0;
  step.command(3);
  EXPECT_EQ(chip.tim1.EGR, 0u);
  EXPECT_EQ(chip.tim1.CR1 & tim::kCr1Cen, 0u);
}

TEST_F(StepTimerTest, LargeJumpsSpreadOverTicks) {
  step.command(400);
  EXPECT_EQ(chip.tim1.RCR, 149u);
  EXPECT_EQ(step.position(), 150);
  EXPECT_EQ(simulate(chip.tim1).rising.size(), 150u);
  EXPECT_LE(simulate(chip.tim1).duration, 900u * 72);
  step.command(400);
  step.command(400);
  EXPECT_EQ(chip.tim1.RCR, 99u);
  EXPECT_EQ(step.position(), 400);
}

TEST_F(StepTimerTest, StopDropsTheRestAndHoldsLow) {
  step.command(-7);
  step.stop();
  EXPECT_EQ(chip.tim1.CR1 & tim::kCr1Cen, 0u);
  EXPECT_EQ(chip.tim1.CNT, 0u);
  EXPECT_EQ(step.position(), -7);  // no catch-up burst after a re-enable
  chip.tim1.EGR = 0;
  step.command(-7);
  EXPECT_EQ(chip.tim1.EGR, 0u);
}

TEST_F(StepTimerTest, StuckTimerIsStoppedNotWaitedForever) {
  chip.step_burst_ends = false;
  step.command(1);
  step.command(2);
  EXPECT_EQ(step.overruns(), 1u);
  EXPECT_EQ(step.position(), 2);
  EXPECT_EQ(chip.tim1.RCR, 0u);
}

}  // namespace
}  // namespace ropegrip::firmware::stm32f103
