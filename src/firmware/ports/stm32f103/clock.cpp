#include "ropegrip/firmware/ports/stm32f103/clock.hpp"

#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {

const char* to_string(ClockStatus status) {
  switch (status) {
    case ClockStatus::kOk:
      return "ok";
    case ClockStatus::kBadSource:
      return "bad source frequency";
    case ClockStatus::kBadPllMul:
      return "bad PLL factor";
    case ClockStatus::kBadDivider:
      return "bad bus divider";
    case ClockStatus::kSysclkTooHigh:
      return "SYSCLK above 72 MHz";
    case ClockStatus::kPclk1TooHigh:
      return "PCLK1 above 36 MHz";
    case ClockStatus::kPclk2TooHigh:
      return "PCLK2 above 72 MHz";
    case ClockStatus::kAdcTooHigh:
      return "ADC clock above 14 MHz";
    case ClockStatus::kHseTimeout:
      return "HSE did not start";
    case ClockStatus::kHsiTimeout:
      return "HSI did not start";
    case ClockStatus::kPllTimeout:
      return "PLL did not lock";
    case ClockStatus::kSwitchTimeout:
      return "clock switch timed out";
  }
  return "?";
}

namespace {

bool switch_system_clock(RccRegs& rcc, std::uint32_t sw) {
  rcc.CFGR = (rcc.CFGR & ~rcc::kCfgrSwMask) | sw << rcc::kCfgrSwShift;
  return wait_until(rcc.CFGR, rcc::kCfgrSwsMask, sw << rcc::kCfgrSwsShift, Until::kEqual,
                    budget::kClockSwitch);
}

void set_flash_latency(FlashRegs& flash, std::uint32_t latency) {
  flash.ACR = (flash.ACR & ~flash::kAcrLatencyMask) | flash::kAcrPrftbe | latency;
}

// Back to the reset state's clock (HSI, PLL off, no wait states needed).
ClockStatus fall_back_to_hsi(RccRegs& rcc, FlashRegs& flash, ClockStatus why) {
  rcc.CR = rcc.CR | rcc::kCrHsiOn;
  if (wait_until(rcc.CR, rcc::kCrHsiRdy, rcc::kCrHsiRdy, Until::kEqual, budget::kOscillator))
    switch_system_clock(rcc, rcc::kSwHsi);
  rcc.CR = rcc.CR & ~(rcc::kCrPllOn | rcc::kCrHseOn);
  rcc.CFGR = rcc.CFGR & ~rcc::kCfgrTreeMask;
  set_flash_latency(flash, 0);
  return why;
}

}  // namespace

ClockStatus configure_clocks(RccRegs& rcc, FlashRegs& flash, const ClockTree& tree) {
  if (tree.status != ClockStatus::kOk) return tree.status;

  // HSI first: the fallback, the source during the change and the flash
  // programming clock.
  rcc.CR = rcc.CR | rcc::kCrHsiOn;
  if (!wait_until(rcc.CR, rcc::kCrHsiRdy, rcc::kCrHsiRdy, Until::kEqual, budget::kOscillator))
    return ClockStatus::kHsiTimeout;
  // A warm start (debugger, bootloader) may run on the PLL: PLLMUL and
  // PLLSRC can only change while it is off.
  if ((rcc.CFGR & rcc::kCfgrSwsMask) != rcc::kSwHsi << rcc::kCfgrSwsShift &&
      !switch_system_clock(rcc, rcc::kSwHsi))
    return ClockStatus::kSwitchTimeout;
  rcc.CR = rcc.CR & ~rcc::kCrPllOn;
  if (!wait_until(rcc.CR, rcc::kCrPllRdy, 0, Until::kEqual, budget::kOscillator))
    return fall_back_to_hsi(rcc, flash, ClockStatus::kPllTimeout);

  if (tree.config.source == ClockSource::kHse) {
    rcc.CR = (rcc.CR & ~rcc::kCrHseByp) | rcc::kCrHseOn;
    if (!wait_until(rcc.CR, rcc::kCrHseRdy, rcc::kCrHseRdy, Until::kEqual, budget::kOscillator))
      return fall_back_to_hsi(rcc, flash, ClockStatus::kHseTimeout);
  }
  // Wait states before the clock goes up (RM0008 §3.3.3), prefetch on.
  set_flash_latency(flash, tree.flash_latency);
  rcc.CFGR = (rcc.CFGR & ~rcc::kCfgrTreeMask) | tree.cfgr;
  if (tree.config.use_pll) {
    rcc.CR = rcc.CR | rcc::kCrPllOn;
    if (!wait_until(rcc.CR, rcc::kCrPllRdy, rcc::kCrPllRdy, Until::kEqual, budget::kOscillator))
      return fall_back_to_hsi(rcc, flash, ClockStatus::kPllTimeout);
  }
  if (!switch_system_clock(rcc, tree.sw))
    return fall_back_to_hsi(rcc, flash, ClockStatus::kSwitchTimeout);
  if (tree.config.source == ClockSource::kHsi) rcc.CR = rcc.CR & ~rcc::kCrHseOn;
  return ClockStatus::kOk;
}

void enable_peripheral_clocks(RccRegs& rcc) {
  rcc.AHBENR = rcc.AHBENR | rcc::kAhbDma1;
  rcc.APB2ENR = rcc.APB2ENR | rcc::kApb2Afio | rcc::kApb2GpioA | rcc::kApb2GpioB | rcc::kApb2GpioC |
                rcc::kApb2Adc1 | rcc::kApb2Tim1 | rcc::kApb2Usart1;
  rcc.APB1ENR = rcc.APB1ENR | rcc::kApb1Tim2 | rcc::kApb1Tim3;
}

ResetCause read_and_clear_reset_cause(RccRegs& rcc) {
  ResetCause c;
  c.csr = rcc.CSR;
  c.low_power = (c.csr & rcc::kCsrLpwrRstf) != 0;
  c.window_watchdog = (c.csr & rcc::kCsrWwdgRstf) != 0;
  c.independent_watchdog = (c.csr & rcc::kCsrIwdgRstf) != 0;
  c.software = (c.csr & rcc::kCsrSftRstf) != 0;
  c.power_on = (c.csr & rcc::kCsrPorRstf) != 0;
  c.pin = (c.csr & rcc::kCsrPinRstf) != 0;
  rcc.CSR = rcc.CSR | rcc::kCsrRmvf;
  return c;
}

bool start_systick(SysTickRegs& systick, std::uint32_t hclk_hz, std::uint32_t rate_hz) {
  const SysTickSetup s = compute_systick(hclk_hz, rate_hz);
  if (!s.ok) return false;
  systick.CTRL = 0;
  systick.LOAD = s.reload;
  systick.VAL = 0;
  systick.CTRL = systick::kCtrlClkSource | systick::kCtrlTickInt | systick::kCtrlEnable;
  return true;
}

}  // namespace ropegrip::firmware::stm32f103
