// SysTick counts per sensing update: a histogram (exact counts up to 255,
// then 16 bins an octave) with the exact least and greatest (the QEMU
// image's instruction measurement, docs/qemu.md §4). Fixed size, no heap;
// portable, so its percentiles are tested on the host.
#pragma once

#include <cstdint>

namespace ropegrip::firmware::qemu {

// Under `-icount shift=0` one instruction takes 1 ns of virtual time and the
// SysTick runs on the 24 MHz core clock: one count is 1000/24 instructions.
inline constexpr std::uint32_t kCoreClockHz = 24'000'000;
constexpr std::uint32_t instructions_from_counts(std::uint32_t counts) {
  return static_cast<std::uint32_t>(
      (static_cast<std::uint64_t>(counts) * 1'000'000'000u + kCoreClockHz / 2) / kCoreClockHz);
}

// Least, greatest and mean of a set of counts (no distribution).
class CountRange {
 public:
  void add(std::uint32_t counts) {
    if (n_ == 0 || counts < min_) min_ = counts;
    if (counts > max_) max_ = counts;
    sum_ += counts;
    ++n_;
  }
  std::uint32_t count() const { return n_; }
  std::uint32_t min() const { return min_; }
  std::uint32_t max() const { return max_; }
  // Rounded to the nearest count.
  std::uint32_t mean() const {
    return n_ == 0 ? 0 : static_cast<std::uint32_t>((sum_ + n_ / 2) / n_);
  }

 private:
  std::uint64_t sum_ = 0;
  std::uint32_t n_ = 0;
  std::uint32_t min_ = 0;
  std::uint32_t max_ = 0;
};

class CountHistogram {
 public:
  // Bins of one count each below kExactBins (10,667 instructions); above,
  // 16 bins per octave (6 % wide) up to the 24-bit SysTick range.
  static constexpr std::uint32_t kExactBins = 256;
  static constexpr std::uint32_t kSubBins = 16;
  static constexpr std::uint32_t kBins = kExactBins + (24 - 8) * kSubBins;  // 512

  static constexpr std::uint32_t bin_of(std::uint32_t counts) {
    if (counts < kExactBins) return counts;
    std::uint32_t octave = 8;  // counts in [2^octave, 2^(octave+1))
    while (octave < 31 && (counts >> (octave + 1)) != 0) ++octave;
    if (octave > 23) return kBins - 1;
    const std::uint32_t sub = (counts >> (octave - 4)) & (kSubBins - 1);
    return kExactBins + (octave - 8) * kSubBins + sub;
  }
  // The least count that falls in `bin`.
  static constexpr std::uint32_t bin_floor(std::uint32_t bin) {
    if (bin < kExactBins) return bin;
    const std::uint32_t octave = 8 + (bin - kExactBins) / kSubBins;
    const std::uint32_t sub = (bin - kExactBins) % kSubBins;
    return (kSubBins + sub) << (octave - 4);
  }

  void add(std::uint32_t counts) {
    if (n_ == 0 || counts < min_) min_ = counts;
    if (counts > max_) max_ = counts;
    std::uint16_t& bin = bins_[bin_of(counts)];
    if (bin == 0xFFFF) {
      saturated_ = true;
    } else {
      ++bin;
    }
    ++n_;
  }
  void reset() {
    for (std::uint16_t& b : bins_) b = 0;
    n_ = min_ = max_ = 0;
    saturated_ = false;
  }
  std::uint32_t count() const { return n_; }
  std::uint32_t min() const { return min_; }
  std::uint32_t max() const { return max_; }
  // A bin overflowed its 16-bit count (after 65535 readings in one bin):
  // the percentiles then count at most 65535 per bin.
  bool saturated() const { return saturated_; }
  // The p-th percentile, nearest rank from below: the (⌊(n − 1)·p / 100⌋)-th
  // smallest value (0-based), exact below kExactBins, else its bin's floor
  // (at most 6 % low); 0 when empty.
  std::uint32_t percentile(std::uint32_t p) const {
    std::uint32_t total = 0;
    for (std::uint32_t b = 0; b < kBins; ++b) total += bins_[b];
    if (total == 0) return 0;
    const std::uint32_t rank = static_cast<std::uint32_t>(static_cast<std::uint64_t>(total - 1) *
                                                          (p > 100 ? 100 : p) / 100);
    std::uint32_t seen = 0;
    for (std::uint32_t b = 0; b < kBins; ++b) {
      seen += bins_[b];
      if (seen > rank) return bin_floor(b);
    }
    return bin_floor(kBins - 1);
  }
  // The lower median.
  std::uint32_t median() const { return percentile(50); }
  // Values above `counts` (exact for counts below kExactBins − 1).
  std::uint32_t count_above(std::uint32_t counts) const {
    std::uint32_t n = 0;
    for (std::uint32_t b = bin_of(counts) + 1; b < kBins; ++b) n += bins_[b];
    return n;
  }

 private:
  std::uint16_t bins_[kBins] = {};
  std::uint32_t n_ = 0;
  std::uint32_t min_ = 0;
  std::uint32_t max_ = 0;
  bool saturated_ = false;
};

}  // namespace ropegrip::firmware::qemu
