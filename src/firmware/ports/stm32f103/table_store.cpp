#include "ropegrip/firmware/ports/stm32f103/table_store.hpp"

namespace ropegrip::firmware::stm32f103 {

bool FlashTableStore::fail(FlashStatus s) {
  last_error_ = s;
  active_ = false;
  return false;
}

bool FlashTableStore::begin(std::size_t total_bytes) {
  active_ = false;
  packer_.reset();
  erased_pages_ = 0;
  last_error_ = FlashStatus::kOk;
  if (total_bytes == 0 || total_bytes > capacity() || flash_.size() / kFlashPageBytes > kMaxPages)
    return fail(FlashStatus::kOutOfRange);
  // Page 0 always: the old blob's header goes first; and the commit marker's
  // page (the last), so that a reset from here on boots the built-in tables
  // until this upload is committed.
  if (const FlashStatus s = flash_.erase_page(0); s != FlashStatus::kOk) return fail(s);
  erased_pages_ = 1;
  const std::size_t last = flash_.size() / kFlashPageBytes - 1;
  if (last > 0 && !flash_.page_blank(last * kFlashPageBytes)) {
    if (const FlashStatus s = flash_.erase_page(last * kFlashPageBytes); s != FlashStatus::kOk)
      return fail(s);
  }
  erased_pages_ |= 1u << last;
  total_ = total_bytes;
  active_ = true;
  return true;
}

bool FlashTableStore::program(const HalfwordPacker::Word& w) {
  const std::size_t page = w.offset / kFlashPageBytes;
  if ((erased_pages_ >> page & 1u) == 0) {
    const std::size_t page_offset = page * kFlashPageBytes;
    if (!flash_.page_blank(page_offset)) {
      if (const FlashStatus s = flash_.erase_page(page_offset); s != FlashStatus::kOk)
        return fail(s);
    }
    erased_pages_ |= 1u << page;
  }
  if (const FlashStatus s = flash_.program(w.offset, w.value); s != FlashStatus::kOk)
    return fail(s);
  return true;
}

bool FlashTableStore::write(std::size_t offset, const std::uint8_t* data, std::size_t size) {
  if (!active_ || data == nullptr || offset != packer_.next() || size > total_ - offset)
    return false;
  HalfwordPacker::Word w{};
  for (std::size_t i = 0; i < size; ++i) {
    if (packer_.push(data[i], &w) && !program(w)) return false;
  }
  return true;
}

bool FlashTableStore::finish() {
  if (!active_) return false;
  HalfwordPacker::Word w{};
  if (packer_.flush(&w) && !program(w)) return false;
  active_ = false;  // the next upload starts with begin()
  return true;
}

bool FlashTableStore::commit() {
  if (active_ || committed()) return committed();  // an upload still open, or done already
  const std::size_t at = flash_.size() - kMarkerBytes;
  for (int i = 0; i < 2; ++i) {
    if (const FlashStatus s = flash_.program(at + 2 * static_cast<std::size_t>(i), kMarker[i]);
        s != FlashStatus::kOk)
      return fail(s);
  }
  return committed();
}

bool FlashTableStore::committed() const {
  const volatile std::uint16_t* m = flash_.memory() + (flash_.size() - kMarkerBytes) / 2;
  return m[0] == kMarker[0] && m[1] == kMarker[1];
}

const std::uint8_t* FlashTableStore::data() const {
  // Flash reads as ordinary memory; only this store writes it, through the
  // controller, never while a reader holds the pointer across a write.
  return reinterpret_cast<const std::uint8_t*>(const_cast<const std::uint16_t*>(flash_.memory()));
}

}  // namespace ropegrip::firmware::stm32f103
