// QEMU's stm32vldiscovery (an STM32F100RB: Cortex-M3, 128 KB flash at
// 0x08000000, 8 KB RAM at 0x20000000, a fixed 24 MHz clock; DESIGN.md §4):
// the addresses the QEMU image touches. QEMU does not emulate RCC or GPIO
// (writes ignored, reads 0): the image writes them as a board would need but
// never waits on one of their flags.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/qemu/usart.hpp"

namespace ropegrip::firmware::qemu::board {

inline constexpr std::uint32_t kCoreClockHz = 24'000'000;  // QEMU's stm32f100 sysclk
inline constexpr std::uint32_t kPclk2Hz = kCoreClockHz;    // APB2 (USART1), no prescaler
inline constexpr std::uint32_t kBaud = 115'200;            // a board's; QEMU ignores it
inline constexpr int kUsart1Irq = 37;                      // RM0041 table 53

inline UsartRegs& usart1() {
  return *reinterpret_cast<UsartRegs*>(0x40013800u);
}

// RCC_APB2ENR (0x40021018): IOPAEN (bit 2), USART1EN (bit 14).
inline volatile std::uint32_t& rcc_apb2enr() {
  return *reinterpret_cast<volatile std::uint32_t*>(0x40021018u);
}
inline constexpr std::uint32_t kApb2EnIopa = 1u << 2;
inline constexpr std::uint32_t kApb2EnUsart1 = 1u << 14;
// GPIOA_CRH (0x40010804): PA9 (TX) alternate push-pull 2 MHz = 0xA, PA10 (RX)
// floating input = 0x4.
inline volatile std::uint32_t& gpioa_crh() {
  return *reinterpret_cast<volatile std::uint32_t*>(0x40010804u);
}

struct SysTickRegisters {
  volatile std::uint32_t csr;  // 0xE000E010 control and status
  volatile std::uint32_t rvr;  // reload value
  volatile std::uint32_t cvr;  // current value (counts down)
  volatile std::uint32_t calib;
};
inline SysTickRegisters& systick() {
  return *reinterpret_cast<SysTickRegisters*>(0xE000E010u);
}
inline constexpr std::uint32_t kSysTickEnable = 1u << 0;
inline constexpr std::uint32_t kSysTickInterrupt = 1u << 1;
inline constexpr std::uint32_t kSysTickCoreClock = 1u << 2;  // else the 3 MHz reference clock
inline constexpr std::uint32_t kSysTickMax = 0x00FF'FFFFu;   // 24-bit counter

// NVIC_ISERn (0xE000E100 + 4n): set-enable of interrupt 32n + bit.
inline void nvic_enable(int irq) {
  auto* iser = reinterpret_cast<volatile std::uint32_t*>(0xE000E100u);
  iser[irq / 32] = 1u << (irq % 32);
}

inline void disable_interrupts() {
  asm volatile("cpsid i" ::: "memory");
}
inline void enable_interrupts() {
  asm volatile("cpsie i" ::: "memory");
}
// Sleeps until an interrupt is pending (taken at once if PRIMASK allows).
inline void wait_for_interrupt() {
  asm volatile("wfi" ::: "memory");
}

}  // namespace ropegrip::firmware::qemu::board
