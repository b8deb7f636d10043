// Test helpers: byte strings, a decoder with its buffer, and raw payloads
// (header + body + CRC) for frames the encoder refuses to make.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::protocol::testing {

using Bytes = std::vector<std::uint8_t>;

struct TestDecoder {
  std::array<std::uint8_t, kMaxPayloadBytes> buffer{};
  FrameDecoder decoder{buffer.data(), buffer.size()};

  // Every status other than kNeedMore, in order; each kFrame's body is kept.
  std::vector<Status> feed(const Bytes& bytes) {
    std::vector<Status> statuses;
    for (std::uint8_t b : bytes) {
      const Status s = decoder.push(b);
      if (s == Status::kNeedMore) continue;
      statuses.push_back(s);
      if (s == Status::kFrame) {
        const Frame& f = decoder.frame();
        bodies.emplace_back(f.body, f.body + f.header.body_length);
        headers.push_back(f.header);
      }
    }
    return statuses;
  }
  std::vector<Bytes> bodies;
  std::vector<FrameHeader> headers;
};

inline Bytes concat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// header + body + CRC-32, any field as given.
inline Bytes raw_payload(std::uint8_t version, std::uint8_t type, std::uint16_t sequence,
                         std::uint16_t stated_length, const Bytes& body) {
  // Sized up front: GCC 12 warns falsely (-Warray-bounds) on insert into a short vector.
  Bytes p(kHeaderBytes + body.size());
  p[0] = version;
  p[1] = type;
  p[2] = static_cast<std::uint8_t>(sequence);
  p[3] = static_cast<std::uint8_t>(sequence >> 8);
  p[4] = static_cast<std::uint8_t>(stated_length);
  p[5] = static_cast<std::uint8_t>(stated_length >> 8);
  std::copy(body.begin(), body.end(), p.begin() + kHeaderBytes);
  const std::uint32_t crc = sensing::crc32(p.data(), p.size());
  for (int b = 0; b < 4; ++b) p.push_back(static_cast<std::uint8_t>(crc >> (8 * b)));
  return p;
}

// 0x00, COBS(payload), 0x00.
inline Bytes frame_of_payload(const Bytes& payload) {
  Bytes out(cobs_max_encoded_bytes(payload.size()) + 2);
  const EncodeResult r =
      cobs_encode(payload.data(), payload.size(), out.data() + 1, out.size() - 2);
  out[0] = 0;
  out.resize(r.size + 2);
  out.back() = 0;
  return out;
}

inline Bytes frame_bytes(MessageType type, std::uint16_t sequence, const Bytes& body) {
  Bytes out(kMaxFrameBytes);
  const EncodeResult r =
      encode_frame(type, sequence, body.data(), body.size(), out.data(), out.size());
  out.resize(r.status == Status::kOk ? r.size : 0);
  return out;
}

}  // namespace ropegrip::protocol::testing
