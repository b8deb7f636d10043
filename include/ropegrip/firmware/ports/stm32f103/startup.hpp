// What the start-up code (startup.cpp) offers the rest of the image.
#pragma once

#include <cstdint>

namespace ropegrip::firmware::stm32f103 {

// The reset handler fills the stack with this word; what is still painted
// was never used.
inline constexpr std::uint32_t kStackPaint = 0xA5A5'A5A5u;

std::uint32_t stack_size_bytes();
// The deepest the stack has been since reset (the painted words left).
std::uint32_t stack_peak_bytes();

// Written by the fault path, kept across the watchdog reset that follows.
struct FaultRecord {
  static constexpr std::uint32_t kMagic = 0xFA17'0001u;
  std::uint32_t magic;
  std::uint32_t kind;  // 1 hard fault, 2 unexpected interrupt, 3 pure virtual, 4 main returned
  std::uint32_t cfsr;  // SCB configurable fault status
  std::uint32_t hfsr;  // SCB hard fault status
  std::uint32_t pc;    // stacked PC of a hard fault (0 if the frame was not in RAM)
  std::uint32_t lr;
};

}  // namespace ropegrip::firmware::stm32f103
