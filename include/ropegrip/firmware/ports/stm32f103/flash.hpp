// The flash programming interface (RM0008 §3.3.3, PM0075): page erase and
// half-word programming of one window of the main flash (the reserved
// sensing-table pages). Each operation unlocks (KEYR key sequence), waits
// out BSY, checks EOP and the error flags, verifies what it wrote, and locks
// again. The HSI must run (it clocks the programming interface).
#pragma once

#include <cstddef>
#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

inline constexpr std::size_t kFlashPageBytes = 1024;  // medium density

enum class FlashStatus : std::uint8_t {
  kOk = 0,
  kOutOfRange,      // outside the window
  kMisaligned,      // page erase not on a page, programming not on a half-word
  kLocked,          // the key sequence did not unlock FLASH_CR
  kBusyTimeout,     // BSY never cleared
  kNotErased,       // programming over a cell that is not 0xFFFF
  kProgramError,    // PGERR
  kWriteProtected,  // WRPRTERR
  kVerifyFailed,    // read back differs
};
const char* to_string(FlashStatus status);

class FlashController {
 public:
  // `memory`: the window as the CPU reads it; `bus_address`: the same
  // window's address for FLASH_AR (equal on the MCU; the host tests back the
  // window with an array). `size_bytes`: a multiple of the page size.
  FlashController(FlashRegs& regs, volatile std::uint16_t* memory, std::uint32_t bus_address,
                  std::size_t size_bytes)
      : regs_(regs), memory_(memory), bus_address_(bus_address), size_(size_bytes) {}

  std::size_t size() const { return size_; }
  const volatile std::uint16_t* memory() const { return memory_; }

  // Erases the page at `offset` (page aligned) and checks it reads 0xFFFF.
  FlashStatus erase_page(std::size_t offset);
  // True if every half-word of the page at `offset` is 0xFFFF.
  bool page_blank(std::size_t offset) const;
  // Programs one half-word at `offset` (even). The cell must be erased
  // (or already hold `value`: nothing to do).
  FlashStatus program(std::size_t offset, std::uint16_t value);

 private:
  FlashStatus unlock();
  void lock();
  FlashStatus finish_operation();

  FlashRegs& regs_;
  volatile std::uint16_t* memory_;
  std::uint32_t bus_address_;
  std::size_t size_;
};

}  // namespace ropegrip::firmware::stm32f103
