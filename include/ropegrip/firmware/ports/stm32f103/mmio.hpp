// The only two places where the drivers wait for the hardware. They are a
// link seam: the MCU image links spin_wait.cpp (a bounded busy loop), the
// host tests link a model of the peripherals that answers each wait the way
// the chip would (sets a ready bit, clears a self-clearing one, erases a
// flash page, ...) or not at all (a timeout path).
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

enum class Until : std::uint8_t {
  kEqual,     // (reg & mask) == value
  kNotEqual,  // (reg & mask) != value
};

// Polls `reg` up to `budget` times; true once the condition holds.
bool wait_until(const Reg& reg, std::uint32_t mask, std::uint32_t value, Until until,
                std::uint32_t budget);

// A short busy delay of about `iterations` × 4 CPU cycles (settling times).
void spin(std::uint32_t iterations);

// Poll budgets (loop iterations of ≥ 4 cycles). Generous: a budget that runs
// out means the peripheral is dead, not slow.
namespace budget {
inline constexpr std::uint32_t kOscillator = 200'000;  // HSE/PLL start-up (≤ ~2 ms typ.)
inline constexpr std::uint32_t kClockSwitch = 10'000;
inline constexpr std::uint32_t kAdcCalibration = 100'000;  // ~100 ADC cycles
inline constexpr std::uint32_t kIwdgUpdate = 100'000;      // ~5 LSI cycles
inline constexpr std::uint32_t kFlashUnlock = 16;
// The CPU stalls while it fetches from flash during an erase (≤ 40 ms) or a
// programming (≤ 70 µs), so the loop rarely spins; the budget covers a
// routine running from RAM as well (40 ms at 72 MHz).
inline constexpr std::uint32_t kFlashOperation = 1'000'000;
inline constexpr std::uint32_t kStepBurst = 20'000;  // a STEP burst's tail (< 1 ms)
inline constexpr std::uint32_t kMicrosCarry = 200;   // ≤ 1 µs
}  // namespace budget

}  // namespace ropegrip::firmware::stm32f103
