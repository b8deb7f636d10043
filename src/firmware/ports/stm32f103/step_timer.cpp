#include "ropegrip/firmware/ports/stm32f103/step_timer.hpp"

#include "ropegrip/firmware/ports/stm32f103/gpio.hpp"
#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {

const char* to_string(StepStatus status) {
  switch (status) {
    case StepStatus::kOk:
      return "ok";
    case StepStatus::kZeroRate:
      return "no step rate";
    case StepStatus::kRateTooHigh:
      return "step period shorter than twice the pulse";
  }
  return "?";
}

StepStatus StepTimer::init(const StepConfig& config) {
  if (!step_config_ok(config)) return StepStatus::kRateTooHigh;
  config_ = config;
  window_counts_ = static_cast<std::uint32_t>(static_cast<std::uint64_t>(config.timer_hz) *
                                              config.window_us / 1'000'000u);
  pulse_counts_ = counts_for_ns(config.timer_hz, config.pulse_ns);

  tim_.CR1 = 0;  // stopped, up-counting, edge-aligned, no ARR preload
  tim_.CR2 = 0;
  tim_.SMCR = 0;
  tim_.DIER = 0;  // no interrupts: the hardware counts the pulses
  // Channel 1 output, PWM mode 2, no preload (written only while stopped).
  tim_.CCMR1 = tim::kOcModePwm2 << tim::kCcmrOc1mShift;
  tim_.CCER = tim::kCcerCc1e;  // active high, CH1N off
  // Idle: a slow period until the first burst sets its own; CNT = 0 < CCR1: low.
  const StepTiming idle = step_timing_for_burst(window_counts_, 1, pulse_counts_);
  tim_.PSC = idle.psc;
  tim_.ARR = idle.arr;
  tim_.CCR1 = idle.ccr;
  tim_.RCR = 0;
  tim_.CR1 = tim::kCr1Opm | tim::kCr1Urs;
  tim_.EGR = tim::kEgrUg;  // load PSC and RCR (buffered), CNT = 0
  tim_.SR = 0;
  tim_.BDTR = tim::kBdtrMoe;  // TIM1's outputs on (no break, no dead time)
  position_ = target_ = 0;
  return StepStatus::kOk;
}

void StepTimer::command(std::int32_t target) {
  target_ = target;
  const std::int64_t delta = static_cast<std::int64_t>(target) - position_;
  if (delta == 0 || window_counts_ == 0) return;
  if ((tim_.CR1 & tim::kCr1Cen) != 0) {
    // The last burst's tail: the tick came early (jitter beyond the window's
    // margin). Let it finish rather than cut pulses.
    ++overruns_;
    if (!wait_until(tim_.CR1, tim::kCr1Cen, 0, Until::kEqual, budget::kStepBurst)) halt_hardware();
  }
  const bool forward = delta > 0;
  const std::uint64_t magnitude = static_cast<std::uint64_t>(forward ? delta : -delta);
  const std::uint32_t pulses =
      magnitude > config_.max_pulses ? config_.max_pulses : static_cast<std::uint32_t>(magnitude);
  // DIR before the first edge: that comes (period − pulse) ≥ one pulse width
  // after the start, far beyond any driver's DIR set-up time (≤ 650 ns).
  write_pin(dir_port_, dir_pin_, forward);
  const StepTiming t = step_timing_for_burst(window_counts_, pulses, pulse_counts_);
  if (t.status != StepStatus::kOk) return;  // cannot happen: init checked max_pulses
  tim_.PSC = t.psc;
  tim_.ARR = t.arr;
  tim_.CCR1 = t.ccr;
  tim_.RCR = pulses - 1;
  tim_.EGR = tim::kEgrUg;  // PSC and RCR take effect, CNT = 0, repetition counter = RCR
  tim_.SR = 0;
  tim_.CR1 = tim::kCr1Opm | tim::kCr1Urs | tim::kCr1Cen;
  position_ += forward ? static_cast<std::int32_t>(pulses) : -static_cast<std::int32_t>(pulses);
}

void StepTimer::halt_hardware() {
  tim_.CR1 = tim::kCr1Opm | tim::kCr1Urs;  // CEN = 0
  tim_.CNT = 0;                            // CNT < CCR1: output low
  tim_.SR = 0;
}

void StepTimer::stop() {
  halt_hardware();
  position_ = target_;
}

}  // namespace ropegrip::firmware::stm32f103
