#include "ropegrip/firmware/ports/stm32f103/adc.hpp"

#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {

const char* to_string(AdcStatus status) {
  switch (status) {
    case AdcStatus::kOk:
      return "ok";
    case AdcStatus::kBadSequence:
      return "bad ADC sequence";
    case AdcStatus::kCalibrationTimeout:
      return "ADC calibration timed out";
  }
  return "?";
}

AdcStatus AdcScanner::start(const AdcSequence& sequence, volatile std::uint16_t* buffer,
                            std::size_t count, std::uint32_t dr_bus_address,
                            std::uint32_t buffer_bus_address) {
  if (sequence.status != AdcStatus::kOk || buffer == nullptr || count == 0 ||
      count % sequence.length != 0 || count > 0xFFFF)
    return AdcStatus::kBadSequence;

  // Power up from power-down; t_STAB ≤ 1 µs, then at least two ADC clock
  // cycles before the calibration (RM0008 §11.4).
  adc_.CR1 = 0;
  adc_.CR2 = adc::kCr2Adon;
  spin(200);
  adc_.CR2 = adc_.CR2 | adc::kCr2RstCal;
  if (!wait_until(adc_.CR2, adc::kCr2RstCal, 0, Until::kEqual, budget::kAdcCalibration))
    return AdcStatus::kCalibrationTimeout;
  adc_.CR2 = adc_.CR2 | adc::kCr2Cal;
  if (!wait_until(adc_.CR2, adc::kCr2Cal, 0, Until::kEqual, budget::kAdcCalibration))
    return AdcStatus::kCalibrationTimeout;

  // DMA1 channel 1: ADC1_DR (16 bit) → buffer, circular, memory increment.
  dma_.CCR = 0;
  dma_.CPAR = dr_bus_address;
  dma_.CMAR = buffer_bus_address;
  dma_.CNDTR = static_cast<std::uint32_t>(count);
  dma_.CCR = dma::kCcrMinc | dma::kCcrPsize16 | dma::kCcrMsize16 | dma::kCcrCirc | dma::kCcrPlHigh |
             dma::kCcrEn;

  adc_.SMPR1 = sequence.smpr1;
  adc_.SMPR2 = sequence.smpr2;
  adc_.SQR1 = sequence.sqr1;
  adc_.SQR2 = sequence.sqr2;
  adc_.SQR3 = sequence.sqr3;
  adc_.CR1 = adc::kCr1Scan;
  // Continuous scans, DMA requests, right aligned, started by SWSTART. ADON
  // stays 1 (writing it with other bits changing starts nothing).
  adc_.CR2 = adc::kCr2Adon | adc::kCr2Cont | adc::kCr2Dma |
             adc::kExtselSwstart << adc::kCr2ExtselShift | adc::kCr2ExtTrig;
  adc_.CR2 = adc_.CR2 | adc::kCr2SwStart;

  buffer_ = buffer;
  count_ = count;
  return AdcStatus::kOk;
}

void AdcScanner::read_mean(std::uint16_t* out, std::size_t channels) const {
  if (buffer_ == nullptr || channels == 0) {
    // Not scanning (start failed): a code no table accepts, so the core
    // faults (adc out of range) instead of running on zeros.
    for (std::size_t c = 0; c < channels; ++c) out[c] = kNoReading;
    return;
  }
  const std::size_t scans = count_ / channels;
  for (std::size_t c = 0; c < channels; ++c) {
    std::uint32_t sum = 0;
    // Half-word reads are atomic: a sample is one scan's or the next's,
    // never torn.
    for (std::size_t s = 0; s < scans; ++s) sum += buffer_[s * channels + c];
    out[c] = static_cast<std::uint16_t>((sum + scans / 2) / scans);
  }
}

}  // namespace ropegrip::firmware::stm32f103
