// What startup.cpp offers the application: the stack's size and high-water mark, and
// the image's exit codes (QEMU's exit status through semihosting).
#pragma once

#include <cstdint>

namespace ropegrip::firmware::qemu::startup {

inline constexpr std::uint32_t kStackPaint = 0x5A5A'A5A5u;

// Exit codes of the image (docs/qemu.md).
inline constexpr int kExitOk = 0;       // the plant went quiet after a run: report, exit
inline constexpr int kExitNoPlant = 2;  // no sensor sample ever came
inline constexpr int kExitFault = 3;    // a CPU fault, unexpected interrupt or pure virtual call
inline constexpr int kExitStack = 4;    // the stack reached its limit
inline constexpr int kExitLink = 5;     // frames or bytes were lost on the way out or in
inline constexpr int kExitSetup = 6;    // the UART could not be set up

// The application (main.cpp), entered after the C++ constructors; its
// return value becomes QEMU's exit code.
int application();

// Bytes between the end of .bss and the top of RAM.
std::uint32_t stack_bytes();
// Bytes of it ever used (the paint overwritten).
std::uint32_t stack_used_bytes();

}  // namespace ropegrip::firmware::qemu::startup
