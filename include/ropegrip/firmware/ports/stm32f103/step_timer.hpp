// STEP pulses from TIM1 channel 1 (RM0008 §14): one burst a control tick,
// counted by the hardware. PWM mode 2 + one-pulse mode + the repetition
// counter: with RCR = n − 1 the timer runs exactly n periods and stops
// itself at the update event, each period low until CCR1 and high (the
// pulse) from CCR1 to ARR. The output is low whenever the timer stands
// (CNT = 0 < CCR1). No interrupt per pulse; the tick only reprograms it.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

enum class StepStatus : std::uint8_t {
  kOk = 0,
  kZeroRate,     // no rate / no clock / no pulses
  kRateTooHigh,  // the period cannot hold the pulse and an equal gap
};
const char* to_string(StepStatus status);

// One step period in timer registers: PSC, ARR (period − 1) and CCR1 (the
// pulse starts there and lasts to the period's end).
struct StepTiming {
  StepStatus status = StepStatus::kZeroRate;
  std::uint16_t psc = 0;
  std::uint16_t arr = 0;
  std::uint16_t ccr = 0;
  std::uint32_t period_counts = 0;  // timer-clock cycles per step, as realised
  std::uint32_t pulse_counts = 0;   // timer-clock cycles high, as realised
};

// period_counts, pulse_counts: in timer-clock cycles. The smallest prescaler
// with ARR ≤ 0xFFFF (the finest resolution); the period is rounded down (a
// burst never outlasts its window) and the pulse up (never shorter than the
// driver needs). At least as long low as high.
constexpr StepTiming step_timing(std::uint32_t period_counts, std::uint32_t pulse_counts) {
  StepTiming t;
  if (period_counts == 0 || pulse_counts == 0) return t;
  const std::uint32_t psc = (period_counts - 1) >> 16;  // ≤ 0xFFFF for any 32-bit period
  const std::uint32_t div = psc + 1;
  const std::uint32_t arr_plus_1 = period_counts / div;
  const std::uint32_t pulse_ticks = (pulse_counts + div - 1) / div;
  if (2 * pulse_ticks > arr_plus_1) {
    t.status = StepStatus::kRateTooHigh;
    return t;
  }
  t.status = StepStatus::kOk;
  t.psc = static_cast<std::uint16_t>(psc);
  t.arr = static_cast<std::uint16_t>(arr_plus_1 - 1);
  t.ccr = static_cast<std::uint16_t>(arr_plus_1 - pulse_ticks);
  t.period_counts = arr_plus_1 * div;
  t.pulse_counts = pulse_ticks * div;
  return t;
}

constexpr std::uint32_t counts_for_ns(std::uint32_t timer_hz, std::uint32_t ns) {
  return static_cast<std::uint32_t>((static_cast<std::uint64_t>(timer_hz) * ns + 999'999'999u) /
                                    1'000'000'000u);
}

// A steady step rate (steps/s).
constexpr StepTiming step_timing_for_rate(std::uint32_t timer_hz, std::uint32_t rate_hz,
                                          std::uint32_t pulse_ns) {
  if (rate_hz == 0 || timer_hz == 0) return {};
  return step_timing((timer_hz + rate_hz / 2) / rate_hz, counts_for_ns(timer_hz, pulse_ns));
}

// `pulses` steps spread evenly over a window of window_counts cycles.
constexpr StepTiming step_timing_for_burst(std::uint32_t window_counts, std::uint32_t pulses,
                                           std::uint32_t pulse_counts) {
  if (pulses == 0) return {};
  return step_timing(window_counts / pulses, pulse_counts);
}

struct StepConfig {
  std::uint32_t timer_hz = 72'000'000;
  std::uint32_t window_us = 900;  // of the 1 ms tick: margin for tick jitter
  std::uint32_t pulse_ns = 2'500;  // STEP high (A4988 ≥ 1 µs, DRV8825 ≥ 1.9 µs, TMC2209 ≥ 100 ns)
  std::uint16_t max_pulses = 150;  // per burst (≤ 256, the 8-bit RCR): 150 kHz
};

// Checks a StepConfig: the fastest burst must fit (true if all bursts do).
constexpr bool step_config_ok(const StepConfig& c) {
  if (c.max_pulses == 0 || c.max_pulses > 256 || c.timer_hz == 0) return false;
  const std::uint32_t window =
      static_cast<std::uint32_t>(static_cast<std::uint64_t>(c.timer_hz) * c.window_us / 1'000'000u);
  return step_timing_for_burst(window, c.max_pulses, counts_for_ns(c.timer_hz, c.pulse_ns))
             .status == StepStatus::kOk;
}

class StepTimer {
 public:
  // `tim`: TIM1 (channel 1 on PA8); `dir_port`/`dir_pin`: the DIR output,
  // high for increasing positions.
  StepTimer(TimRegs& tim, GpioRegs& dir_port, int dir_pin)
      : tim_(tim), dir_port_(dir_port), dir_pin_(dir_pin) {}

  // Stopped, output low, channel 1 in PWM mode 2, one-pulse mode.
  StepStatus init(const StepConfig& config);
  // Start the burst that takes the drive from its position to `target`
  // (absolute microsteps) within the window; beyond max_pulses, the rest
  // follows in the next bursts. Waits out a previous burst's tail first.
  void command(std::int32_t target);
  // Stops now (the driver is being disabled): output low; pulses of a burst
  // in progress are lost and the position is taken as reached.
  void stop();

  std::int32_t position() const { return position_; }  // issued steps
  std::int32_t target() const { return target_; }
  // Bursts that found the previous one still running.
  std::uint32_t overruns() const { return overruns_; }

 private:
  void halt_hardware();

  TimRegs& tim_;
  GpioRegs& dir_port_;
  int dir_pin_;
  StepConfig config_{};
  std::uint32_t window_counts_ = 0;
  std::uint32_t pulse_counts_ = 0;
  std::int32_t position_ = 0;
  std::int32_t target_ = 0;
  std::uint32_t overruns_ = 0;
};

}  // namespace ropegrip::firmware::stm32f103
