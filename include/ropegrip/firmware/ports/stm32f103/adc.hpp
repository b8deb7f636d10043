// ADC1 scanning the angle sensors continuously (RM0008 §11), DMA1 channel 1
// copying each conversion into a circular buffer of the last few scans; a
// reading is the rounded mean of those scans per channel. 12-bit, right
// aligned, software-started, no interrupts.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103 {

// SMPx codes: sampling time in ADC clock cycles.
enum class SampleTime : std::uint8_t {
  k1_5 = 0,
  k7_5 = 1,
  k13_5 = 2,
  k28_5 = 3,
  k41_5 = 4,
  k55_5 = 5,
  k71_5 = 6,
  k239_5 = 7,
};

// Conversion time of one channel, in half ADC cycles: sampling + 12.5 cycles.
constexpr std::uint32_t conversion_half_cycles(SampleTime t) {
  constexpr std::uint32_t kSampleHalfCycles[8] = {3, 15, 27, 57, 83, 111, 143, 479};
  return kSampleHalfCycles[static_cast<int>(t)] + 25;
}

enum class AdcStatus : std::uint8_t {
  kOk = 0,
  kBadSequence,         // 0 or more than 16 conversions, or a channel above 17
  kCalibrationTimeout,  // RSTCAL or CAL never cleared
};
const char* to_string(AdcStatus status);

// The sequence and sample-time registers for a regular scan of `channels`.
struct AdcSequence {
  AdcStatus status = AdcStatus::kBadSequence;
  std::uint32_t smpr1 = 0;  // channels 10 … 17
  std::uint32_t smpr2 = 0;  // channels 0 … 9
  std::uint32_t sqr1 = 0;   // L and SQ13 … SQ16
  std::uint32_t sqr2 = 0;   // SQ7 … SQ12
  std::uint32_t sqr3 = 0;   // SQ1 … SQ6
  std::uint8_t length = 0;
};

constexpr AdcSequence compute_adc_sequence(const std::uint8_t* channels, std::size_t count,
                                           SampleTime sample_time) {
  AdcSequence s;
  if (count == 0 || count > 16) return s;
  const auto smp = static_cast<std::uint32_t>(sample_time);
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t ch = channels[i];
    if (ch > 17) return AdcSequence{};
    if (ch < 10)
      s.smpr2 |= smp << (3 * ch);
    else
      s.smpr1 |= smp << (3 * (ch - 10));
    if (i < 6)
      s.sqr3 |= ch << (5 * i);
    else if (i < 12)
      s.sqr2 |= ch << (5 * (i - 6));
    else
      s.sqr1 |= ch << (5 * (i - 12));
  }
  s.sqr1 |= static_cast<std::uint32_t>(count - 1) << adc::kSqr1LShift;
  s.length = static_cast<std::uint8_t>(count);
  s.status = AdcStatus::kOk;
  return s;
}

class AdcScanner {
 public:
  // What read_mean() gives before a successful start(): above any 12-bit code.
  static constexpr std::uint16_t kNoReading = 0xFFFF;

  // `dma_channel`: DMA1 channel 1 (ADC1's request line).
  AdcScanner(AdcRegs& adc, DmaChannelRegs& dma_channel) : adc_(adc), dma_(dma_channel) {}

  // Power-up, calibration, then continuous scanning of `sequence` into
  // `buffer` (count half-words, a multiple of the sequence length). The bus
  // addresses are given separately (on the host they are not pointers).
  AdcStatus start(const AdcSequence& sequence, volatile std::uint16_t* buffer, std::size_t count,
                  std::uint32_t dr_bus_address, std::uint32_t buffer_bus_address);

  // Mean of every scan in the buffer, per position in the sequence.
  void read_mean(std::uint16_t* out, std::size_t channels) const;
  bool running() const { return buffer_ != nullptr; }

 private:
  AdcRegs& adc_;
  DmaChannelRegs& dma_;
  const volatile std::uint16_t* buffer_ = nullptr;
  std::size_t count_ = 0;
};

}  // namespace ropegrip::firmware::stm32f103
