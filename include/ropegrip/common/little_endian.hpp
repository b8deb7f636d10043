// Little-endian byte layouts shared by the sensing-table blob and the serial
// protocol: fixed-width reads and writes, and the visitors that walk a
// field description one value at a time. Header-only, freestanding-friendly
// (runs on the MCU as on the host).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace ropegrip::little_endian {

inline void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int b = 0; b < 4; ++b) p[b] = static_cast<std::uint8_t>(v >> (8 * b));
}
inline std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int b = 0; b < 4; ++b) v |= static_cast<std::uint32_t>(p[b]) << (8 * b);
  return v;
}

template <class T>
using Bits = std::conditional_t<sizeof(T) == 4, std::uint32_t,
                                std::conditional_t<sizeof(T) == 2, std::uint16_t, std::uint8_t>>;

// The value's bits (float, enum and signed alike, through memcpy: no UB).
template <class T>
std::uint32_t to_bits(T value) {
  Bits<T> bits = 0;
  static_assert(sizeof bits == sizeof value, "fields are 1, 2 or 4 bytes");
  std::memcpy(&bits, &value, sizeof value);
  return bits;
}

template <class T>
T from_bits(std::uint32_t raw) {
  const auto bits = static_cast<Bits<T>>(raw);
  T value;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

// Visitors for a field description `visit(fields, visitor)`.
struct SizeCounter {
  std::size_t bytes = 0;
  template <class T>
  void operator()(const T&) {
    bytes += sizeof(T);
  }
};

template <class Sink>  // Sink::put(uint8_t)
struct Writer {
  Sink& sink;
  template <class T>
  void operator()(const T& value) {
    const std::uint32_t bits = to_bits(value);
    for (std::size_t b = 0; b < sizeof(T); ++b)
      sink.put(static_cast<std::uint8_t>(bits >> (8 * b)));
  }
};

struct BufferSink {
  std::uint8_t* out;
  void put(std::uint8_t byte) { *out++ = byte; }
};

struct Reader {
  const std::uint8_t* in;
  template <class T>
  void operator()(T& value) {
    std::uint32_t bits = 0;
    for (std::size_t b = 0; b < sizeof(T); ++b)
      bits |= static_cast<std::uint32_t>(*in++) << (8 * b);
    value = from_bits<T>(bits);
  }
};

}  // namespace ropegrip::little_endian
