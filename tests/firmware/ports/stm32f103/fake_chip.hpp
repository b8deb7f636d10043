// A fake STM32F103 register map for the host tests: every block the port
// touches, zero-initialised like after reset (where the reset value matters
// the test sets it), plus a model of the hardware that answers the drivers'
// waits (mmio.hpp's seam, fake_chip.cpp): oscillators become ready, the
// clock switch follows SW, self-clearing bits clear, the flash controller
// erases and programs a host array with NOR-flash rules.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103::testing {

struct FakeChip {
  RccRegs rcc{};
  FlashRegs flash{};
  GpioRegs gpioa{}, gpiob{}, gpioc{};
  TimRegs tim1{}, tim2{}, tim3{};
  AdcRegs adc{};
  DmaRegs dma{};
  UsartRegs usart{};
  IwdgRegs iwdg{};
  SysTickRegs systick{};
  NvicRegs nvic{};
  ScbRegs scb{};

  // Behaviour switches (a dead part never answers).
  bool hsi_works = true;
  bool hse_works = true;
  bool pll_locks = true;
  bool adc_calibrates = true;
  bool flash_unlocks = true;
  bool flash_write_protected = false;  // erase/program raise WRPRTERR
  bool step_burst_ends = true;         // TIM1 CEN clears when waited for

  // The flash window the controller under test owns, as a host array, and
  // its bus address (FLASH_AR values map into it).
  std::vector<std::uint16_t> flash_memory;
  std::uint32_t flash_bus_address = 0x0800'E000;
  // What the cells held before the current programming (the model checks
  // a write landed on an erased cell, as the hardware does).
  std::vector<std::uint16_t> flash_shadow;
  int flash_erases = 0;
  int flash_programs = 0;
  int flash_violations = 0;  // programmed/erased while locked, or over data

  // USART: DR holds kNoByte until the driver writes a byte; the model takes
  // it into usart_sent when the driver polls SR.
  static constexpr std::uint32_t kNoByte = 0xFFFF'FFFFu;
  std::vector<std::uint8_t> usart_sent;

  int waits = 0;                           // wait_until calls
  int polls = 0;                           // model steps (one a register read in a wait)
  int spins = 0;                           // spin() calls
  std::uint32_t timer_ticks_per_poll = 1;  // TIM2 CNT advance per poll

  FakeChip();
  ~FakeChip();
  FakeChip(const FakeChip&) = delete;
  FakeChip& operator=(const FakeChip&) = delete;

  void resize_flash(std::size_t bytes);
  // Sets a flash cell behind the controller's back (as if programmed earlier).
  void poke_flash(std::size_t offset, std::uint16_t value) {
    flash_memory[offset / 2] = value;
    flash_shadow[offset / 2] = value;
  }
  // One step of the hardware while a driver polls `reg`.
  void step(const volatile std::uint32_t* reg);
};

}  // namespace ropegrip::firmware::stm32f103::testing
