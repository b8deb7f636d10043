// ARM semihosting (the "Semihosting for AArch32 and AArch64" spec, v2): the
// QEMU image's debug console and exit code. Needs QEMU's
// `-semihosting-config enable=on,target=native`; on a board without a
// debugger attached the BKPT would fault, so only the QEMU image uses it.
#pragma once

#include <cstdint>

namespace ropegrip::firmware::qemu::semihosting {

// SYS_WRITE0: a NUL-terminated string to QEMU's console (its stderr).
void write0(const char* text);
// SYS_EXIT_EXTENDED (ADP_Stopped_ApplicationExit, code): QEMU exits with `code`.
[[noreturn]] void exit(int code);

// One console line, assembled in a fixed buffer (no printf, no heap) and
// written with one SYS_WRITE0. Text past the buffer is cut.
class Line {
 public:
  Line& operator<<(const char* text);
  Line& operator<<(std::uint32_t value);
  Line& operator<<(std::int32_t value);
  // Writes the line with a newline and starts over.
  void end();

 private:
  void put(char c);
  char buffer_[200] = {};
  std::uint32_t size_ = 0;
};

}  // namespace ropegrip::firmware::qemu::semihosting
