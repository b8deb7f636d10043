// The clock tree (RM0008 §7.2): a constexpr model that turns a choice of
// source, PLL factor and bus dividers into every bus frequency, the flash
// wait states and the RCC_CFGR value, with the datasheet's limits checked;
// the register sequence that applies it; the reset cause; SysTick.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

enum class ClockSource : std::uint8_t {
  kHsi,  // the 8 MHz RC oscillator (±1 % at 25 °C); into the PLL as HSI/2
  kHse,  // the crystal
};

struct ClockConfig {
  ClockSource source = ClockSource::kHse;
  std::uint32_t source_hz = 8'000'000;
  bool use_pll = true;
  std::uint8_t pll_mul = 9;   // 2 … 16
  std::uint16_t ahb_div = 1;  // 1, 2, 4, 8, 16, 64, 128, 256, 512
  std::uint8_t apb1_div = 2;  // 1, 2, 4, 8, 16
  std::uint8_t apb2_div = 1;
  std::uint8_t adc_div = 6;  // 2, 4, 6, 8 (from PCLK2)
};

enum class ClockStatus : std::uint8_t {
  kOk = 0,
  kBadSource,      // HSE outside 4–16 MHz, HSI not 8 MHz
  kBadPllMul,      // outside ×2 … ×16
  kBadDivider,     // a divider the bus cannot have
  kSysclkTooHigh,  // > 72 MHz
  kPclk1TooHigh,   // > 36 MHz
  kPclk2TooHigh,   // > 72 MHz
  kAdcTooHigh,     // > 14 MHz
  kHseTimeout,     // the crystal did not start
  kHsiTimeout,
  kPllTimeout,     // the PLL did not lock
  kSwitchTimeout,  // SWS never showed the new source
};
const char* to_string(ClockStatus status);

struct ClockTree {
  ClockStatus status = ClockStatus::kOk;
  ClockConfig config;
  std::uint32_t sysclk_hz = 0;
  std::uint32_t hclk_hz = 0;   // AHB: core, SysTick, DMA
  std::uint32_t pclk1_hz = 0;  // APB1: TIM2–4, USART2/3, IWDG interface
  std::uint32_t pclk2_hz = 0;  // APB2: GPIO, ADC, TIM1, USART1
  std::uint32_t tim1_hz = 0;   // TIM1 kernel clock (×2 when APB2 is divided)
  std::uint32_t tim2_hz = 0;   // TIM2–4 kernel clock (×2 when APB1 is divided)
  std::uint32_t adc_hz = 0;
  std::uint32_t usb_hz = 0;        // PLL / 1.5 (48 MHz only at 72 MHz; unused here)
  std::uint8_t flash_latency = 0;  // wait states: 0 ≤ 24 MHz, 1 ≤ 48 MHz, 2 ≤ 72 MHz
  std::uint32_t cfgr = 0;          // RCC_CFGR without SW (kCfgrTreeMask bits)
  std::uint32_t sw = 0;            // RCC_CFGR.SW for the system clock source
};

namespace detail {
constexpr int ahb_code(std::uint16_t div) {
  switch (div) {
    case 1:
      return 0;
    case 2:
      return 8;
    case 4:
      return 9;
    case 8:
      return 10;
    case 16:
      return 11;
    case 64:
      return 12;
    case 128:
      return 13;
    case 256:
      return 14;
    case 512:
      return 15;
    default:
      return -1;
  }
}
constexpr int apb_code(std::uint8_t div) {
  switch (div) {
    case 1:
      return 0;
    case 2:
      return 4;
    case 4:
      return 5;
    case 8:
      return 6;
    case 16:
      return 7;
    default:
      return -1;
  }
}
constexpr int adc_code(std::uint8_t div) {
  switch (div) {
    case 2:
      return 0;
    case 4:
      return 1;
    case 6:
      return 2;
    case 8:
      return 3;
    default:
      return -1;
  }
}
}  // namespace detail

constexpr ClockTree compute_clock_tree(const ClockConfig& c) {
  ClockTree t;
  t.config = c;
  const auto fail = [&t](ClockStatus s) {
    t.status = s;
    return t;
  };
  if (c.source == ClockSource::kHse && (c.source_hz < 4'000'000 || c.source_hz > 16'000'000))
    return fail(ClockStatus::kBadSource);
  if (c.source == ClockSource::kHsi && c.source_hz != 8'000'000)
    return fail(ClockStatus::kBadSource);
  const int hpre = detail::ahb_code(c.ahb_div);
  const int ppre1 = detail::apb_code(c.apb1_div);
  const int ppre2 = detail::apb_code(c.apb2_div);
  const int adcpre = detail::adc_code(c.adc_div);
  if (hpre < 0 || ppre1 < 0 || ppre2 < 0 || adcpre < 0) return fail(ClockStatus::kBadDivider);

  std::uint32_t cfgr = static_cast<std::uint32_t>(hpre) << rcc::kCfgrHpreShift |
                       static_cast<std::uint32_t>(ppre1) << rcc::kCfgrPpre1Shift |
                       static_cast<std::uint32_t>(ppre2) << rcc::kCfgrPpre2Shift |
                       static_cast<std::uint32_t>(adcpre) << rcc::kCfgrAdcpreShift;
  std::uint64_t sysclk = c.source_hz;
  if (c.use_pll) {
    if (c.pll_mul < 2 || c.pll_mul > 16) return fail(ClockStatus::kBadPllMul);
    const std::uint64_t pll_in = c.source == ClockSource::kHse ? c.source_hz : c.source_hz / 2;
    sysclk = pll_in * c.pll_mul;
    cfgr |= static_cast<std::uint32_t>(c.pll_mul - 2) << rcc::kCfgrPllMulShift;
    if (c.source == ClockSource::kHse) cfgr |= rcc::kCfgrPllSrc;
    t.usb_hz = static_cast<std::uint32_t>(sysclk * 2 / 3);  // USBPRE = 0: PLL / 1.5
    t.sw = rcc::kSwPll;
  } else {
    t.sw = c.source == ClockSource::kHse ? rcc::kSwHse : rcc::kSwHsi;
  }
  if (sysclk > 72'000'000) return fail(ClockStatus::kSysclkTooHigh);
  t.sysclk_hz = static_cast<std::uint32_t>(sysclk);
  t.hclk_hz = t.sysclk_hz / c.ahb_div;
  t.pclk1_hz = t.hclk_hz / c.apb1_div;
  t.pclk2_hz = t.hclk_hz / c.apb2_div;
  if (t.pclk1_hz > 36'000'000) return fail(ClockStatus::kPclk1TooHigh);
  if (t.pclk2_hz > 72'000'000) return fail(ClockStatus::kPclk2TooHigh);
  t.tim2_hz = c.apb1_div == 1 ? t.pclk1_hz : 2 * t.pclk1_hz;
  t.tim1_hz = c.apb2_div == 1 ? t.pclk2_hz : 2 * t.pclk2_hz;
  t.adc_hz = t.pclk2_hz / c.adc_div;
  if (t.adc_hz > 14'000'000) return fail(ClockStatus::kAdcTooHigh);
  t.flash_latency = t.sysclk_hz <= 24'000'000 ? 0 : t.sysclk_hz <= 48'000'000 ? 1 : 2;
  t.cfgr = cfgr;
  return t;
}

// The board's clock: 8 MHz crystal × 9 = 72 MHz, APB1 36 MHz, ADC 12 MHz.
inline constexpr ClockConfig kClockHse72{};
// Without a working crystal: HSI/2 × 16 = 64 MHz (every driver derives its
// values from the tree, so the firmware runs on at ±1–3 % clock accuracy).
inline constexpr ClockConfig kClockHsi64{ClockSource::kHsi, 8'000'000, true, 16, 1, 2, 1, 6};
// The reset clock: HSI 8 MHz, no PLL.
inline constexpr ClockConfig kClockHsi8{ClockSource::kHsi, 8'000'000, false, 2, 1, 1, 1, 2};

inline constexpr ClockTree kTreeHse72 = compute_clock_tree(kClockHse72);
static_assert(kTreeHse72.status == ClockStatus::kOk && kTreeHse72.sysclk_hz == 72'000'000 &&
              kTreeHse72.pclk1_hz == 36'000'000 && kTreeHse72.pclk2_hz == 72'000'000 &&
              kTreeHse72.tim1_hz == 72'000'000 && kTreeHse72.tim2_hz == 72'000'000 &&
              kTreeHse72.adc_hz == 12'000'000 && kTreeHse72.flash_latency == 2);
static_assert(compute_clock_tree(kClockHsi64).status == ClockStatus::kOk);
static_assert(compute_clock_tree(kClockHsi8).status == ClockStatus::kOk);

// Switches the system clock to `tree` (from any running state: first back
// to HSI, PLL off, then source, wait states, dividers, PLL, switch). HSI is
// left on: the flash programming interface runs from it. On a timeout the
// system is left on HSI at 8 MHz (kClockHsi8's tree is then valid).
ClockStatus configure_clocks(RccRegs& rcc, FlashRegs& flash, const ClockTree& tree);

// The peripheral clocks this port uses (DMA1, AFIO, GPIOA–C, ADC1, TIM1,
// USART1; TIM2, TIM3).
void enable_peripheral_clocks(RccRegs& rcc);

struct ResetCause {
  bool low_power = false, window_watchdog = false, independent_watchdog = false, software = false,
       power_on = false, pin = false;
  std::uint32_t csr = 0;
};
// Reads RCC_CSR's reset flags, then clears them (RMVF) so the next reset
// reports afresh.
ResetCause read_and_clear_reset_cause(RccRegs& rcc);

// SysTick from HCLK (PM0056 §4.5): reload = hclk / rate − 1 ≤ 2^24 − 1, exact.
struct SysTickSetup {
  bool ok = false;
  std::uint32_t reload = 0;
};
constexpr SysTickSetup compute_systick(std::uint32_t hclk_hz, std::uint32_t rate_hz) {
  if (rate_hz == 0 || hclk_hz % rate_hz != 0) return {};
  const std::uint32_t counts = hclk_hz / rate_hz;
  if (counts < 2 || counts - 1 > systick::kMaxReload) return {};
  return {true, counts - 1};
}
static_assert(compute_systick(72'000'000, 1000).ok &&
              compute_systick(72'000'000, 1000).reload == 71'999);
// Starts the SysTick interrupt at rate_hz; false if compute_systick refuses.
bool start_systick(SysTickRegs& systick, std::uint32_t hclk_hz, std::uint32_t rate_hz);

}  // namespace ropegrip::firmware::stm32f103
