// The QEMU image's histogram of SysTick counts: exact bins, then 16 an
// octave; percentiles by nearest rank from below; the instruction scale.
#include "ropegrip/firmware/ports/qemu/count_histogram.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace ropegrip::firmware::qemu {
namespace {

TEST(CountHistogram, OneCountIsAThousandOverTwentyFourInstructions) {
  EXPECT_EQ(instructions_from_counts(0), 0u);
  EXPECT_EQ(instructions_from_counts(24), 1000u);
  EXPECT_EQ(instructions_from_counts(48), 2000u);
  EXPECT_EQ(instructions_from_counts(1), 42u);  // 41.67, rounded
  EXPECT_EQ(instructions_from_counts(0xFFFFFF), 699'050'625u);
}

TEST(CountHistogram, EveryCountFallsInTheBinItsFloorStartsAndTheBinsAreOrdered) {
  using H = CountHistogram;
  for (std::uint32_t c = 0; c < (1u << 24); c += 13) {
    const std::uint32_t b = H::bin_of(c);
    ASSERT_LT(b, H::kBins);
    ASSERT_LE(H::bin_floor(b), c) << c;
    if (b + 1 < H::kBins) {
      ASSERT_GT(H::bin_floor(b + 1), c) << c;
    }
  }
  EXPECT_EQ(H::bin_of(255), 255u);
  EXPECT_EQ(H::bin_of(256), 256u);
  EXPECT_EQ(H::bin_of(0xFFFFFF), H::kBins - 1);
  EXPECT_EQ(H::bin_of(0xFFFFFFFF), H::kBins - 1);
  // Above the exact range a bin is at most 1/16 of its floor wide.
  for (std::uint32_t b = H::kExactBins; b + 1 < H::kBins; ++b)
    EXPECT_LE(H::bin_floor(b + 1) - H::bin_floor(b), H::bin_floor(b) / 16) << b;
}

TEST(CountHistogram, PercentilesMatchSortingBelowTheExactLimit) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::uint32_t> d(20, 250);
  CountHistogram h;
  std::vector<std::uint32_t> v;
  for (int i = 0; i < 1001; ++i) {
    v.push_back(d(rng));
    h.add(v.back());
  }
  std::sort(v.begin(), v.end());
  EXPECT_EQ(h.count(), 1001u);
  EXPECT_EQ(h.min(), v.front());
  EXPECT_EQ(h.max(), v.back());
  EXPECT_EQ(h.median(), v[500]);
  EXPECT_EQ(h.percentile(90), v[900]);
  EXPECT_EQ(h.percentile(0), v.front());
  EXPECT_EQ(h.percentile(100), v.back());
  const auto above = static_cast<std::uint32_t>(
      std::count_if(v.begin(), v.end(), [](std::uint32_t x) { return x > 48; }));
  EXPECT_EQ(h.count_above(48), above);
}

TEST(CountHistogram, LargeCountsReadWithinABinAndTheExtremesStayExact) {
  CountHistogram h;
  h.add(40);
  h.add(18'030);
  h.add(18'030);
  EXPECT_EQ(h.max(), 18'030u);
  const std::uint32_t p = h.median();
  EXPECT_LE(p, 18'030u);
  EXPECT_GE(p, 18'030u - 18'030u / 16);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.median(), 0u);
}

TEST(CountRange, MinMeanMax) {
  CountRange r;
  EXPECT_EQ(r.mean(), 0u);
  for (std::uint32_t c : {10u, 20u, 31u}) r.add(c);
  EXPECT_EQ(r.count(), 3u);
  EXPECT_EQ(r.min(), 10u);
  EXPECT_EQ(r.max(), 31u);
  EXPECT_EQ(r.mean(), 20u);  // 61 / 3, rounded
}

}  // namespace
}  // namespace ropegrip::firmware::qemu
