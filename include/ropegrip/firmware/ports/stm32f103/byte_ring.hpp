// A single-producer single-consumer byte ring between an interrupt handler
// and the main loop: one side only moves head_, the other only tail_, each
// index published with release/acquire order (lock-free 16-bit atomics on
// the Cortex-M3: plain ldrh/strh with barriers). Capacity is N − 1.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>

namespace ropegrip::firmware::stm32f103 {

template <std::size_t N>
class ByteRing {
  static_assert(N >= 2 && (N & (N - 1)) == 0 && N <= 32768, "a power of two");
  static_assert(std::atomic<std::uint16_t>::is_always_lock_free);

 public:
  static constexpr std::size_t kCapacity = N - 1;

  // Producer side.
  bool push(std::uint8_t byte) {
    const std::uint16_t head = head_.load(std::memory_order_relaxed);
    const std::uint16_t next = static_cast<std::uint16_t>((head + 1) & (N - 1));
    if (next == tail_.load(std::memory_order_acquire)) return false;
    items_[head] = byte;
    head_.store(next, std::memory_order_release);
    return true;
  }
  std::size_t free_space() const {
    return kCapacity -
           ((head_.load(std::memory_order_relaxed) - tail_.load(std::memory_order_acquire)) &
            (N - 1));
  }

  // Consumer side.
  bool pop(std::uint8_t* out) {
    const std::uint16_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    *out = items_[tail];
    tail_.store(static_cast<std::uint16_t>((tail + 1) & (N - 1)), std::memory_order_release);
    return true;
  }
  bool empty() const {
    return tail_.load(std::memory_order_acquire) == head_.load(std::memory_order_acquire);
  }
  std::size_t size() const { return kCapacity - free_space(); }

 private:
  std::uint8_t items_[N] = {};
  std::atomic<std::uint16_t> head_{0};  // next slot to fill (producer)
  std::atomic<std::uint16_t> tail_{0};  // next slot to read (consumer)
};

}  // namespace ropegrip::firmware::stm32f103
