#include "ropegrip/firmware/ports/stm32f103/flash.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "fake_chip.hpp"
#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/firmware/ports/stm32f103/board.hpp"
#include "ropegrip/firmware/ports/stm32f103/table_store.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::firmware::stm32f103 {
namespace {

using testing::FakeChip;

class FlashTest : public ::testing::Test {
 protected:
  static bool give_flash(FakeChip& c) {
    c.resize_flash(board::kTableAreaBytes);
    c.flash_bus_address = board::kTableAreaBase;
    return true;
  }
  FakeChip chip;
  bool sized_ = give_flash(chip);  // before `flash` takes the array's address
  FlashController flash{chip.flash, chip.flash_memory.data(), board::kTableAreaBase,
                        board::kTableAreaBytes};
};

TEST_F(FlashTest, ErasesAPageAndLocksAgain) {
  for (std::size_t i = 0; i < 1024; i += 2) chip.poke_flash(1024 + i, 0x1234);
  ASSERT_FALSE(flash.page_blank(1024));
  ASSERT_EQ(flash.erase_page(1024), FlashStatus::kOk);
  EXPECT_TRUE(flash.page_blank(1024));
  EXPECT_EQ(chip.flash.AR, board::kTableAreaBase + 1024);
  EXPECT_EQ(chip.flash.KEYR, flash::kKey2);  // the key sequence's last word
  EXPECT_EQ(chip.flash.CR, flash::kCrLock);  // PER off, locked
  EXPECT_EQ(chip.flash_erases, 1);
  EXPECT_EQ(chip.flash_violations, 0);
}

TEST_F(FlashTest, ProgramsHalfWords) {
  ASSERT_EQ(flash.program(10, 0xBEEF), FlashStatus::kOk);
  EXPECT_EQ(chip.flash_memory[5], 0xBEEF);
  EXPECT_EQ(chip.flash.CR, flash::kCrLock);
  EXPECT_EQ(chip.flash_programs, 1);
  // The same value again: nothing to do. Another: the cell is not erased.
  EXPECT_EQ(flash.program(10, 0xBEEF), FlashStatus::kOk);
  EXPECT_EQ(chip.flash_programs, 1);
  EXPECT_EQ(flash.program(10, 0x1111), FlashStatus::kNotErased);
  EXPECT_EQ(chip.flash_memory[5], 0xBEEF);
  EXPECT_EQ(chip.flash_violations, 0);
}

TEST_F(FlashTest, RefusesBadAddresses) {
  EXPECT_EQ(flash.program(3, 0), FlashStatus::kMisaligned);
  EXPECT_EQ(flash.program(board::kTableAreaBytes, 0), FlashStatus::kOutOfRange);
  EXPECT_EQ(flash.erase_page(100), FlashStatus::kMisaligned);
  EXPECT_EQ(flash.erase_page(board::kTableAreaBytes), FlashStatus::kOutOfRange);
  EXPECT_FALSE(flash.page_blank(board::kTableAreaBytes));
  EXPECT_EQ(chip.flash_erases + chip.flash_programs, 0);
}

TEST_F(FlashTest, ReportsHardwareErrors) {
  chip.flash_unlocks = false;
  EXPECT_EQ(flash.program(0, 1), FlashStatus::kLocked);
  EXPECT_EQ(chip.flash_memory[0], 0xFFFF);
  chip.flash_unlocks = true;
  chip.flash_write_protected = true;
  EXPECT_EQ(flash.program(0, 1), FlashStatus::kWriteProtected);
  EXPECT_EQ(flash.erase_page(0), FlashStatus::kWriteProtected);
  EXPECT_EQ(chip.flash.CR, flash::kCrLock);
  chip.flash_write_protected = false;
  EXPECT_EQ(flash.program(0, 1), FlashStatus::kOk);  // stale flags were cleared
  chip.flash.SR = flash::kSrBsy;                     // a controller that never finishes
  EXPECT_EQ(flash.program(2, 1), FlashStatus::kBusyTimeout);
}

// ---- Half-word packing ----------------------------------------------------

TEST(HalfwordPacker, LittleEndianPairsAndAPaddedTail) {
  HalfwordPacker p;
  HalfwordPacker::Word w{};
  EXPECT_FALSE(p.push(0x11, &w));
  ASSERT_TRUE(p.push(0x22, &w));
  EXPECT_EQ(w.offset, 0u);
  EXPECT_EQ(w.value, 0x2211);
  EXPECT_FALSE(p.push(0x33, &w));
  EXPECT_TRUE(p.pending());
  EXPECT_EQ(p.next(), 3u);
  ASSERT_TRUE(p.flush(&w));
  EXPECT_EQ(w.offset, 2u);
  EXPECT_EQ(w.value, 0xFF33);  // high byte left erased
  EXPECT_FALSE(p.flush(&w));
}

// ---- The table store -------------------------------------------------------

class TableStoreTest : public FlashTest {
 protected:
  FlashTableStore store{flash};

  std::vector<std::uint8_t> random_blob(std::size_t size, unsigned seed) {
    std::mt19937 rng(seed);
    std::vector<std::uint8_t> blob(size);
    for (auto& b : blob) b = static_cast<std::uint8_t>(rng());
    return blob;
  }
  // Odd, even and one-byte chunks in turn.
  bool upload(const std::vector<std::uint8_t>& blob) {
    if (!store.begin(blob.size())) return false;
    static constexpr std::size_t kSizes[] = {7, 200, 13, 1, 1, 64, 199, 2};
    std::size_t at = 0;
    for (int i = 0; at < blob.size(); ++i) {
      const std::size_t n = std::min(kSizes[i % 8], blob.size() - at);
      if (!store.write(at, blob.data() + at, n)) return false;
      at += n;
    }
    return store.finish();
  }
};

TEST_F(TableStoreTest, OddChunksLandByteExact) {
  EXPECT_EQ(store.capacity(), 8192u - 4u);  // the last word is the commit marker
  const std::vector<std::uint8_t> blob = random_blob(3001, 1);
  ASSERT_TRUE(upload(blob)) << to_string(store.last_error());
  EXPECT_EQ(std::memcmp(store.data(), blob.data(), blob.size()), 0);
  EXPECT_EQ(store.data()[3001], 0xFF);  // the padding byte
  EXPECT_EQ(chip.flash_violations, 0);
  EXPECT_EQ(chip.flash_programs, 1501);  // ⌈3001 / 2⌉ half-words
  EXPECT_EQ(chip.flash_erases, 1);       // page 0; pages 1, 2 were blank
}

TEST_F(TableStoreTest, ErasesEachPageItReachesOnce) {
  for (std::size_t i = 0; i < board::kTableAreaBytes; i += 2) chip.poke_flash(i, 0x0000);
  const std::vector<std::uint8_t> blob = random_blob(5724 + 14, 2);  // a table blob's size
  ASSERT_TRUE(upload(blob));
  EXPECT_EQ(std::memcmp(store.data(), blob.data(), blob.size()), 0);
  // ⌈5738 / 1024⌉ and the marker's page 7; page 6 keeps its old data.
  EXPECT_EQ(chip.flash_erases, 7);
  EXPECT_EQ(chip.flash_memory[6 * 512], 0x0000);
  EXPECT_EQ(chip.flash_violations, 0);
  // A second upload over the first.
  const std::vector<std::uint8_t> again = random_blob(4000, 3);
  ASSERT_TRUE(upload(again));
  EXPECT_EQ(std::memcmp(store.data(), again.data(), again.size()), 0);
  EXPECT_EQ(chip.flash_violations, 0);
}

// Boot takes a stored blob only once it is committed (the last word of the
// area): an upload never committed, or a new one begun, leaves the board on
// its built-in tables after a reset.
TEST_F(TableStoreTest, OnlyACommittedUploadIsKeptForTheNextBoot) {
  EXPECT_FALSE(store.committed());  // blank flash
  const std::vector<std::uint8_t> blob = random_blob(3000, 6);
  ASSERT_TRUE(store.begin(blob.size()));
  ASSERT_TRUE(store.write(0, blob.data(), blob.size()));
  EXPECT_FALSE(store.commit());  // still open: no finish() yet
  ASSERT_TRUE(store.finish());
  EXPECT_FALSE(store.committed());
  ASSERT_TRUE(store.commit());
  EXPECT_TRUE(store.committed());
  EXPECT_TRUE(store.commit());  // once is enough
  EXPECT_EQ(std::memcmp(store.data(), blob.data(), blob.size()), 0);
  EXPECT_EQ(chip.flash_violations, 0);
  // A new upload begins: the old one is no longer kept, whatever follows.
  ASSERT_TRUE(store.begin(100));
  EXPECT_FALSE(store.committed());
  ASSERT_TRUE(upload(random_blob(100, 7)));
  EXPECT_FALSE(store.committed());
  EXPECT_FALSE(store.begin(store.capacity() + 1));  // the marker is not the blob's
}

TEST_F(TableStoreTest, BeginWipesTheOldHeaderAtOnce) {
  for (std::size_t i = 0; i < 64; i += 2) chip.poke_flash(i, 0x4752);
  ASSERT_TRUE(store.begin(100));
  EXPECT_TRUE(flash.page_blank(0));
}

TEST_F(TableStoreTest, RefusesOutOfOrderOversizeAndUnstarted) {
  const std::vector<std::uint8_t> blob = random_blob(300, 4);
  EXPECT_FALSE(store.write(0, blob.data(), 10));  // no begin()
  EXPECT_FALSE(store.finish());
  EXPECT_FALSE(store.begin(0));
  EXPECT_FALSE(store.begin(board::kTableAreaBytes + 1));
  ASSERT_TRUE(store.begin(300));
  EXPECT_TRUE(store.write(0, blob.data(), 11));
  EXPECT_FALSE(store.write(12, blob.data(), 10));   // a gap
  EXPECT_FALSE(store.write(0, blob.data(), 10));    // a repeat
  EXPECT_FALSE(store.write(11, blob.data(), 290));  // beyond total
  EXPECT_TRUE(store.write(11, blob.data() + 11, 289));
  EXPECT_TRUE(store.finish());
  EXPECT_EQ(std::memcmp(store.data(), blob.data(), 300), 0);
}

TEST_F(TableStoreTest, AFlashErrorEndsTheUpload) {
  ASSERT_TRUE(store.begin(100));
  chip.flash_write_protected = true;
  const std::vector<std::uint8_t> blob = random_blob(100, 5);
  EXPECT_FALSE(store.write(0, blob.data(), 100));
  EXPECT_EQ(store.last_error(), FlashStatus::kWriteProtected);
  chip.flash_write_protected = false;
  EXPECT_FALSE(store.write(100, blob.data(), 0));  // needs a new begin()
}

TEST_F(TableStoreTest, TheDefaultTablesRoundTripThroughFlash) {
  std::vector<std::uint8_t> blob(sensing::tables_blob_size());
  std::size_t written = 0;
  ASSERT_EQ(sensing::serialize_tables(kDefaultTables, blob.data(), blob.size(), &written),
            sensing::TablesStatus::kOk);
  ASSERT_TRUE(upload(blob));
  sensing::SensingTables staging, active;
  // What main() does at boot: parse the whole area.
  EXPECT_EQ(sensing::parse_tables(store.data(), store.capacity(), &staging, &active).status,
            sensing::TablesStatus::kOk);
  EXPECT_EQ(active.adc_modulus, kDefaultTables.adc_modulus);
  EXPECT_EQ(active.column_count, kDefaultTables.column_count);
  // And a half-finished upload never parses.
  ASSERT_TRUE(store.begin(blob.size()));
  ASSERT_TRUE(store.write(0, blob.data(), 1000));
  EXPECT_NE(sensing::parse_tables(store.data(), store.capacity(), &staging, &active).status,
            sensing::TablesStatus::kOk);
}

}  // namespace
}  // namespace ropegrip::firmware::stm32f103
