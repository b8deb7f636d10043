// The core's TableStore in the reserved flash pages (the last 8 KB): an
// upload's chunks arrive in order with any byte count; flash takes only
// half-words, so a trailing odd byte waits for the next chunk's first byte
// (or for finish(), padded with the erased value 0xFF). Pages are erased as
// the upload reaches them (one erase stalls the CPU ~20–40 ms: spreading
// them keeps each stall to one page), skipping pages already blank. begin()
// erases the first page at once: the old blob is gone before the first byte
// of the new one is written, so a reset mid-upload boots the built-in
// tables rather than a half-written blob (whose CRC would fail anyway).
#pragma once

#include <cstddef>
#include <cstdint>

#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/firmware/ports/stm32f103/flash.hpp"

namespace ropegrip::firmware::stm32f103 {

// Byte stream from offset 0 → little-endian half-words at even offsets.
class HalfwordPacker {
 public:
  struct Word {
    std::size_t offset;
    std::uint16_t value;
  };
  void reset() {
    next_ = 0;
    pending_ = false;
  }
  // Takes the byte at next(); true (and *out) when it completes a half-word.
  bool push(std::uint8_t byte, Word* out) {
    ++next_;
    if (!pending_) {
      low_ = byte;
      pending_ = true;
      return false;
    }
    pending_ = false;
    *out = {next_ - 2, static_cast<std::uint16_t>(low_ | byte << 8)};
    return true;
  }
  // The half-word with a pending low byte, high byte 0xFF (erased).
  bool flush(Word* out) {
    if (!pending_) return false;
    pending_ = false;
    *out = {next_ - 1, static_cast<std::uint16_t>(0xFF00u | low_)};
    return true;
  }
  std::size_t next() const { return next_; }
  bool pending() const { return pending_; }

 private:
  std::size_t next_ = 0;
  std::uint8_t low_ = 0;
  bool pending_ = false;
};

class FlashTableStore final : public core::TableStore {
 public:
  static constexpr std::size_t kMaxPages = 32;

  explicit FlashTableStore(FlashController& flash) : flash_(flash) {}

  // The area less its last word, the commit marker.
  static constexpr std::size_t kMarkerBytes = 4;
  static constexpr std::uint16_t kMarker[2] = {0xC0DE, 0x7AB1};
  std::size_t capacity() const override { return flash_.size() - kMarkerBytes; }
  bool begin(std::size_t total_bytes) override;
  bool write(std::size_t offset, const std::uint8_t* data, std::size_t size) override;
  bool finish() override;
  bool commit() override;
  bool committed() const override;
  // The window, memory-mapped (valid between uploads and after finish()).
  const std::uint8_t* data() const override;

  FlashStatus last_error() const { return last_error_; }

 private:
  bool program(const HalfwordPacker::Word& w);
  bool fail(FlashStatus s);

  FlashController& flash_;
  HalfwordPacker packer_;
  std::size_t total_ = 0;
  bool active_ = false;
  std::uint32_t erased_pages_ = 0;  // bit p: page p erased for this upload
  FlashStatus last_error_ = FlashStatus::kOk;
};

}  // namespace ropegrip::firmware::stm32f103
