// The host side of the wait seam (mmio.hpp) and the fake chip's model.
#include "fake_chip.hpp"

#include <cstdlib>

#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {
namespace testing {
namespace {
FakeChip* g_chip = nullptr;
}

FakeChip::FakeChip() {
  g_chip = this;
  flash.CR = flash::kCrLock;  // reset value: locked
  usart.DR = kNoByte;
}

FakeChip::~FakeChip() {
  g_chip = nullptr;
}

void FakeChip::resize_flash(std::size_t bytes) {
  flash_memory.assign(bytes / 2, 0xFFFF);
  flash_shadow = flash_memory;
}

void FakeChip::step(const volatile std::uint32_t* reg) {
  ++polls;
  if (reg == &rcc.CR) {
    const std::uint32_t cr = rcc.CR;
    std::uint32_t next = cr & ~(rcc::kCrHsiRdy | rcc::kCrHseRdy | rcc::kCrPllRdy);
    if ((cr & rcc::kCrHsiOn) != 0 && hsi_works) next |= rcc::kCrHsiRdy;
    if ((cr & rcc::kCrHseOn) != 0 && hse_works) next |= rcc::kCrHseRdy;
    if ((cr & rcc::kCrPllOn) != 0 && pll_locks) next |= rcc::kCrPllRdy;
    rcc.CR = next;
  } else if (reg == &rcc.CFGR) {
    const std::uint32_t cfgr = rcc.CFGR;
    const std::uint32_t sw = cfgr & rcc::kCfgrSwMask;
    const std::uint32_t cr = rcc.CR;
    const bool ready = (sw == rcc::kSwHsi && (cr & rcc::kCrHsiRdy) != 0) ||
                       (sw == rcc::kSwHse && (cr & rcc::kCrHseRdy) != 0) ||
                       (sw == rcc::kSwPll && (cr & rcc::kCrPllRdy) != 0);
    if (ready) rcc.CFGR = (cfgr & ~rcc::kCfgrSwsMask) | sw << rcc::kCfgrSwsShift;
  } else if (reg == &adc.CR2) {
    if (adc_calibrates) adc.CR2 = adc.CR2 & ~(adc::kCr2Cal | adc::kCr2RstCal);
  } else if (reg == &flash.CR) {
    if (flash_unlocks && flash.KEYR == flash::kKey2) flash.CR = flash.CR & ~flash::kCrLock;
  } else if (reg == &flash.SR) {
    // SR's flags are write-1-to-clear, which a plain struct cannot do: the
    // driver's clearing writes leave 1s here. The driver clears before each
    // operation, so an operation's end sets SR to exactly its own result.
    const std::uint32_t cr = flash.CR;
    std::uint32_t result = flash::kSrEop;
    if ((cr & flash::kCrPer) != 0 && (cr & flash::kCrStrt) != 0) {
      if ((cr & flash::kCrLock) != 0) ++flash_violations;
      const std::uint32_t offset = flash.AR - flash_bus_address;
      if (flash_write_protected) {
        result |= flash::kSrWrprtErr;
      } else if (offset % 1024 == 0 && offset / 2 + 512 <= flash_memory.size()) {
        for (std::size_t i = 0; i < 512; ++i) flash_memory[offset / 2 + i] = 0xFFFF;
        ++flash_erases;
      }
      flash.CR = cr & ~flash::kCrStrt;
      flash.SR = result;
      flash_shadow = flash_memory;
    } else if ((cr & flash::kCrPg) != 0) {
      // The driver wrote into the window: check and account every change.
      for (std::size_t i = 0; i < flash_memory.size(); ++i) {
        if (flash_memory[i] == flash_shadow[i]) continue;
        if ((cr & flash::kCrLock) != 0) ++flash_violations;
        if (flash_write_protected) {
          flash_memory[i] = flash_shadow[i];
          result |= flash::kSrWrprtErr;
        } else if (flash_shadow[i] != 0xFFFF && flash_memory[i] != 0) {
          // The hardware refuses: PGERR, the cell keeps its value.
          ++flash_violations;
          flash_memory[i] = flash_shadow[i];
          result |= flash::kSrPgErr;
        } else {
          ++flash_programs;
        }
      }
      flash.SR = result;
      flash_shadow = flash_memory;
    }
  } else if (reg == &tim1.CR1) {
    if (step_burst_ends) {
      tim1.CR1 = tim1.CR1 & ~tim::kCr1Cen;
      tim1.CNT = 0;
    }
  } else if (reg == &usart.SR) {
    // The transmitter takes each byte at once.
    if (usart.DR != kNoByte) {
      usart_sent.push_back(static_cast<std::uint8_t>(usart.DR));
      usart.DR = kNoByte;
    }
    usart.SR = usart.SR | usart::kSrTxe | usart::kSrTc;
  } else if (reg == &tim2.CNT) {
    tim2.CNT = (tim2.CNT + timer_ticks_per_poll) & 0xFFFF;
  }
}

}  // namespace testing

bool wait_until(const Reg& reg, std::uint32_t mask, std::uint32_t value, Until until,
                std::uint32_t budget) {
  testing::FakeChip* chip = testing::g_chip;
  if (chip == nullptr) std::abort();  // a driver ran without a fake chip
  ++chip->waits;
  // The hardware moves on while the driver polls: one model step a read.
  for (std::uint32_t i = 0; i <= budget; ++i) {
    chip->step(&reg);
    const bool equal = (reg & mask) == value;
    if (equal == (until == Until::kEqual)) return true;
  }
  return false;
}

void spin(std::uint32_t) {
  if (testing::g_chip != nullptr) ++testing::g_chip->spins;
}

}  // namespace ropegrip::firmware::stm32f103
