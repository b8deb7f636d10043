#include "ropegrip/firmware/ports/stm32f103/flash.hpp"

#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {

const char* to_string(FlashStatus status) {
  switch (status) {
    case FlashStatus::kOk:
      return "ok";
    case FlashStatus::kOutOfRange:
      return "outside the flash window";
    case FlashStatus::kMisaligned:
      return "misaligned flash address";
    case FlashStatus::kLocked:
      return "flash did not unlock";
    case FlashStatus::kBusyTimeout:
      return "flash stayed busy";
    case FlashStatus::kNotErased:
      return "flash cell not erased";
    case FlashStatus::kProgramError:
      return "flash programming error";
    case FlashStatus::kWriteProtected:
      return "flash page write-protected";
    case FlashStatus::kVerifyFailed:
      return "flash verify failed";
  }
  return "?";
}

FlashStatus FlashController::unlock() {
  if (!wait_until(regs_.SR, flash::kSrBsy, 0, Until::kEqual, budget::kFlashOperation))
    return FlashStatus::kBusyTimeout;
  if ((regs_.CR & flash::kCrLock) != 0) {
    regs_.KEYR = flash::kKey1;
    regs_.KEYR = flash::kKey2;
    if (!wait_until(regs_.CR, flash::kCrLock, 0, Until::kEqual, budget::kFlashUnlock))
      return FlashStatus::kLocked;
  }
  // Stale flags of an earlier operation (write 1 to clear).
  regs_.SR = flash::kSrEop | flash::kSrPgErr | flash::kSrWrprtErr;
  return FlashStatus::kOk;
}

void FlashController::lock() {
  regs_.CR = flash::kCrLock;
}  // PG, PER, STRT cleared too

FlashStatus FlashController::finish_operation() {
  if (!wait_until(regs_.SR, flash::kSrBsy, 0, Until::kEqual, budget::kFlashOperation)) {
    lock();
    return FlashStatus::kBusyTimeout;
  }
  const std::uint32_t sr = regs_.SR;
  regs_.SR = flash::kSrEop | flash::kSrPgErr | flash::kSrWrprtErr;
  lock();
  if ((sr & flash::kSrWrprtErr) != 0) return FlashStatus::kWriteProtected;
  if ((sr & flash::kSrPgErr) != 0) return FlashStatus::kProgramError;
  return FlashStatus::kOk;
}

bool FlashController::page_blank(std::size_t offset) const {
  if (offset % kFlashPageBytes != 0 || offset + kFlashPageBytes > size_) return false;
  const volatile std::uint16_t* page = memory_ + offset / 2;
  for (std::size_t i = 0; i < kFlashPageBytes / 2; ++i)
    if (page[i] != 0xFFFF) return false;
  return true;
}

FlashStatus FlashController::erase_page(std::size_t offset) {
  if (offset % kFlashPageBytes != 0) return FlashStatus::kMisaligned;
  if (offset + kFlashPageBytes > size_) return FlashStatus::kOutOfRange;
  if (const FlashStatus s = unlock(); s != FlashStatus::kOk) return s;
  regs_.CR = flash::kCrPer;
  regs_.AR = bus_address_ + static_cast<std::uint32_t>(offset);
  regs_.CR = flash::kCrPer | flash::kCrStrt;
  if (const FlashStatus s = finish_operation(); s != FlashStatus::kOk) return s;
  return page_blank(offset) ? FlashStatus::kOk : FlashStatus::kVerifyFailed;
}

FlashStatus FlashController::program(std::size_t offset, std::uint16_t value) {
  if (offset % 2 != 0) return FlashStatus::kMisaligned;
  if (offset + 2 > size_) return FlashStatus::kOutOfRange;
  volatile std::uint16_t& cell = memory_[offset / 2];
  const std::uint16_t before = cell;
  if (before == value) return FlashStatus::kOk;
  if (before != 0xFFFF) return FlashStatus::kNotErased;
  if (const FlashStatus s = unlock(); s != FlashStatus::kOk) return s;
  regs_.CR = flash::kCrPg;
  cell = value;  // a half-word write: the only width the interface accepts
  if (const FlashStatus s = finish_operation(); s != FlashStatus::kOk) return s;
  return cell == value ? FlashStatus::kOk : FlashStatus::kVerifyFailed;
}

}  // namespace ropegrip::firmware::stm32f103
