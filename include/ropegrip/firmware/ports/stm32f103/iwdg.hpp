// The independent watchdog (RM0008 §19): clocked by the LSI RC (30–60 kHz,
// 40 kHz nominal), timeout = 4 · 2^PR · (RLR + 1) / f_LSI. Once started it
// cannot be stopped; only a reset does.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

inline constexpr std::uint32_t kLsiNominalHz = 40'000;
inline constexpr std::uint32_t kLsiMinHz = 30'000;  // datasheet DS5319 table 21
inline constexpr std::uint32_t kLsiMaxHz = 60'000;

enum class IwdgStatus : std::uint8_t {
  kOk = 0,
  kTooShort,       // below one count at /4
  kTooLong,        // above 4096 counts at /256
  kUpdateTimeout,  // PVU/RVU never cleared
};

struct IwdgSetup {
  IwdgStatus status = IwdgStatus::kTooShort;
  std::uint8_t pr = 0;            // divider 4 << pr
  std::uint16_t rlr = 0;          // 0 … 4095
  std::uint32_t nominal_us = 0;   // at 40 kHz
  std::uint32_t shortest_us = 0;  // at 60 kHz: the earliest a missed kick resets
  std::uint32_t longest_us = 0;   // at 30 kHz
};

// The finest prescaler that reaches timeout_us at the nominal LSI.
constexpr IwdgSetup compute_iwdg(std::uint32_t timeout_us, std::uint32_t lsi_hz = kLsiNominalHz) {
  IwdgSetup s;
  for (std::uint8_t pr = 0; pr <= 6; ++pr) {
    const std::uint64_t div = 4u << pr;
    const std::uint64_t counts =
        (static_cast<std::uint64_t>(timeout_us) * lsi_hz + div * 500'000) / (div * 1'000'000);
    if (counts == 0) return s;  // kTooShort
    if (counts > 4096) continue;
    s.status = IwdgStatus::kOk;
    s.pr = pr;
    s.rlr = static_cast<std::uint16_t>(counts - 1);
    s.nominal_us = static_cast<std::uint32_t>(counts * div * 1'000'000 / kLsiNominalHz);
    s.shortest_us = static_cast<std::uint32_t>(counts * div * 1'000'000 / kLsiMaxHz);
    s.longest_us = static_cast<std::uint32_t>(counts * div * 1'000'000 / kLsiMinHz);
    return s;
  }
  s.status = IwdgStatus::kTooLong;
  return s;
}

// Starts the watchdog (which also starts the LSI), sets PR/RLR and reloads.
IwdgStatus start_iwdg(IwdgRegs& iwdg, const IwdgSetup& setup);
inline void kick_iwdg(IwdgRegs& iwdg) {
  iwdg.KR = iwdg::kKeyReload;
}

}  // namespace ropegrip::firmware::stm32f103
