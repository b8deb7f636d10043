// The Blue Pill board (STM32F103C8, 8 MHz crystal) as wired in
// docs/hardware.md: pins, link speed, timing constants, the flash layout.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/adc.hpp"
#include "ropegrip/firmware/ports/stm32f103/clock.hpp"
#include "ropegrip/firmware/ports/stm32f103/flash.hpp"
#include "ropegrip/firmware/ports/stm32f103/iwdg.hpp"
#include "ropegrip/firmware/ports/stm32f103/step_timer.hpp"
#include "ropegrip/firmware/ports/stm32f103/usart.hpp"

namespace ropegrip::firmware::stm32f103::board {

// ---- Pins (port, index) -------------------------------------------------
// PA0, PA1, PA2: ADC12_IN0..2, the angle sensors of fingers 0, 1, 2.
inline constexpr std::uint8_t kAdcChannels[3] = {0, 1, 2};
inline constexpr int kAdcPins[3] = {0, 1, 2};  // on GPIOA
// PA8: TIM1_CH1, STEP.
inline constexpr int kStepPin = 8;  // GPIOA
// PA9: USART1_TX, PA10: USART1_RX.
inline constexpr int kUsartTxPin = 9;   // GPIOA
inline constexpr int kUsartRxPin = 10;  // GPIOA
// PB12: DIR (high: closing, increasing microsteps).
inline constexpr int kDirPin = 12;  // GPIOB
// PB13: driver ENABLE, active low (A4988/DRV8825 ~EN, TMC2209 EN).
inline constexpr int kEnablePin = 13;  // GPIOB
inline constexpr bool kEnableActiveLow = true;
// PB14: open-limit (home) switch, normally open to GND, internal pull-up:
// closed = low = active. A broken wire reads "not at the limit": homing then
// fails with a fault instead of zeroing in the wrong place.
inline constexpr int kHomePin = 14;  // GPIOB
inline constexpr bool kHomeActiveLow = true;
inline constexpr int kHomeDebounceTicks = 3;  // equal samples (1 ms apart) to change
// PC13: the on-board LED, active low.
inline constexpr int kLedPin = 13;  // GPIOC

// ---- Link ------------------------------------------------------------------
// 921600 baud 8N1: the 100 Hz telemetry (76-byte frames) is 8 % of the line;
// at 115200 it would be 66 %.
inline constexpr std::uint32_t kBaud = 921'600;
static_assert(compute_baud(kTreeHse72.pclk2_hz, kBaud).status == BaudStatus::kOk);
static_assert(compute_baud(compute_clock_tree(kClockHsi64).pclk2_hz, kBaud).status ==
              BaudStatus::kOk);
static_assert(compute_baud(compute_clock_tree(kClockHsi8).pclk2_hz, kBaud).status !=
              BaudStatus::kOk);  // on the reset clock only 115200 and below
inline constexpr std::uint32_t kFallbackBaud = 115'200;
static_assert(compute_baud(compute_clock_tree(kClockHsi8).pclk2_hz, kFallbackBaud).status ==
              BaudStatus::kOk);

// ---- Timing ------------------------------------------------------------
inline constexpr std::uint32_t kTickHz = 1000;  // the control tick (CoreParams' 1 ms)
inline constexpr std::uint16_t kTelemetryEveryTicks = 10;
inline constexpr StepConfig kStepConfig{kTreeHse72.tim1_hz, 900, 2'500, 150};
static_assert(step_config_ok(kStepConfig));
// ADC at 12 MHz with the longest sampling (239.5 cycles, for a potentiometer
// wiper's source impedance): a scan of the three channels every 63 µs; a
// reading averages the last 8 scans (the last ~0.5 ms).
inline constexpr SampleTime kAdcSampleTime = SampleTime::k239_5;
inline constexpr std::size_t kAdcScansAveraged = 8;
inline constexpr AdcSequence kAdcSequence = compute_adc_sequence(kAdcChannels, 3, kAdcSampleTime);
static_assert(kAdcSequence.status == AdcStatus::kOk);
// Watchdog: kicked every tick; 250 ms leaves room for a flash page erase
// (≤ 40 ms, the CPU stalls) at the fastest LSI.
inline constexpr IwdgSetup kWatchdog = compute_iwdg(250'000);
static_assert(kWatchdog.status == IwdgStatus::kOk && kWatchdog.shortest_us > 100'000);

// Interrupt priorities (upper nibble): the UART receiver above the tick.
inline constexpr std::uint8_t kUsartPriority = 0x40;
inline constexpr std::uint8_t kSysTickPriority = 0x80;

// ---- Flash layout (the linker script's) --------------------------------------
inline constexpr std::uint32_t kFlashBase = 0x0800'0000;
inline constexpr std::uint32_t kFlashBytes = 64 * 1024;
inline constexpr std::uint32_t kTableAreaBytes = 8 * 1024;  // pages 56 … 63
inline constexpr std::uint32_t kTableAreaBase = kFlashBase + kFlashBytes - kTableAreaBytes;
static_assert(kTableAreaBase == 0x0800'E000 && kTableAreaBytes % kFlashPageBytes == 0);

}  // namespace ropegrip::firmware::stm32f103::board
