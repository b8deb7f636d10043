// Framing: COBS, the header and CRC, and a decoder that rejects and counts
// every kind of bad frame, resyncs on the next delimiter, and never returns a
// frame whose CRC does not hold.
#include "ropegrip/protocol/framing.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "stream_helpers.hpp"

namespace ropegrip::protocol {
namespace {

using testing::Bytes;
using testing::concat;
using testing::frame_bytes;
using testing::frame_of_payload;
using testing::raw_payload;
using testing::TestDecoder;

Bytes ack_body(std::uint16_t acked) {
  return {static_cast<std::uint8_t>(acked), static_cast<std::uint8_t>(acked >> 8)};
}

Bytes good_frame(std::uint16_t sequence) {
  return frame_bytes(MessageType::kAck, sequence, ack_body(0xBEEF));
}

// A telemetry-sized body with zeros and runs, so COBS has blocks to get wrong.
Bytes telemetry_like_body() {
  Bytes body(87);  // the telemetry body's size (docs/protocol.md §4)
  for (std::size_t i = 0; i < body.size(); ++i)
    body[i] = static_cast<std::uint8_t>(i % 7 == 0 ? 0 : 3 * i + 1);
  return body;
}

Bytes cobs(const Bytes& raw) {
  Bytes out(cobs_max_encoded_bytes(raw.size()));
  const EncodeResult r = cobs_encode(raw.data(), raw.size(), out.data(), out.size());
  EXPECT_EQ(r.status, Status::kOk);
  out.resize(r.size);
  return out;
}

TEST(Cobs, EncodesTheReferenceVectors) {
  // Cheshire & Baker's canonical encoding (as on Wikipedia's COBS page).
  EXPECT_EQ(cobs({0x00}), (Bytes{0x01, 0x01}));
  EXPECT_EQ(cobs({0x00, 0x00}), (Bytes{0x01, 0x01, 0x01}));
  EXPECT_EQ(cobs({0x00, 0x11, 0x00}), (Bytes{0x01, 0x02, 0x11, 0x01}));
  EXPECT_EQ(cobs({0x11, 0x22, 0x00, 0x33}), (Bytes{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(cobs({0x11, 0x22, 0x33, 0x44}), (Bytes{0x05, 0x11, 0x22, 0x33, 0x44}));
  EXPECT_EQ(cobs({0x11, 0x00, 0x00, 0x00}), (Bytes{0x02, 0x11, 0x01, 0x01, 0x01}));
  Bytes run(254);
  for (std::size_t i = 0; i < run.size(); ++i) run[i] = static_cast<std::uint8_t>(i + 1);
  Bytes expected = concat({{0xFF}, run});
  EXPECT_EQ(cobs(run), expected);  // a full last block has no trailing 0x01
  Bytes run_zero = concat({run, {0x00}});
  EXPECT_EQ(cobs(run_zero), concat({expected, {0x01, 0x01}}));
  Bytes zero_run = concat({{0x00}, run});
  EXPECT_EQ(cobs(zero_run), concat({{0x01}, expected}));
  Bytes small(2);
  EXPECT_EQ(cobs_encode(run.data(), run.size(), small.data(), small.size()).status,
            Status::kBufferTooSmall);
}

TEST(FrameDecoder, DecodesAFrameWithItsHeaderAndBody) {
  TestDecoder d;
  const Bytes body = telemetry_like_body();
  const Bytes frame = frame_bytes(MessageType::kTelemetry, 0x1234, body);
  ASSERT_FALSE(frame.empty());
  EXPECT_EQ(frame.front(), 0x00);
  EXPECT_EQ(frame.back(), 0x00);
  EXPECT_EQ(std::count(frame.begin() + 1, frame.end() - 1, 0x00), 0);
  EXPECT_EQ(d.feed(frame), (std::vector<Status>{Status::kFrame}));
  EXPECT_EQ(d.headers[0].version, kProtocolVersion);
  EXPECT_EQ(d.headers[0].type, MessageType::kTelemetry);
  EXPECT_EQ(d.headers[0].sequence, 0x1234);
  EXPECT_EQ(d.bodies[0], body);
  EXPECT_EQ(d.decoder.counters().frames, 1u);
  EXPECT_EQ(d.decoder.counters().errors(), 0u);
}

TEST(FrameDecoder, RunsOfMoreThan254BytesSurviveCobs) {
  // A 256-byte body of non-zero bytes: too long for any type, so the frame
  // ends as kBadLength, which the decoder only reaches with a CRC that holds.
  TestDecoder d;
  Bytes body(kMaxBodyBytes, 0xA5);
  EXPECT_EQ(d.feed(frame_bytes(MessageType::kTableChunk, 0x0101, body)),
            (std::vector<Status>{Status::kBadLength}));
  EXPECT_EQ(d.decoder.counters().bad_length, 1u);
  EXPECT_EQ(d.decoder.counters().bad_crc, 0u);
}

TEST(FrameDecoder, EmptyFramesBetweenDelimitersAreIgnored) {
  TestDecoder d;
  EXPECT_TRUE(d.feed({0, 0, 0, 0}).empty());
  EXPECT_EQ(d.decoder.counters().errors(), 0u);
  EXPECT_EQ(d.feed(concat({good_frame(1), {0, 0}, good_frame(2)})),
            (std::vector<Status>{Status::kFrame, Status::kFrame}));
}

TEST(FrameDecoder, EverySingleBitFlipIsRejectedCountedAndTheNextFrameDecodes) {
  const Bytes bad = frame_bytes(MessageType::kTelemetry, 40, telemetry_like_body());
  const Bytes next = good_frame(41);
  int flips = 0;
  for (std::size_t i = 0; i < bad.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      Bytes corrupt = bad;
      corrupt[i] ^= static_cast<std::uint8_t>(1u << bit);
      TestDecoder d;
      // Mid-stream (after a frame): a flip of the leading delimiter too is an
      // error, not the tail of a frame sent before the decoder listened.
      const std::vector<Status> s = d.feed(concat({good_frame(39), corrupt, next}));
      ++flips;
      // Two frames, and the second is the good one after the corrupt one.
      ASSERT_EQ(std::count(s.begin(), s.end(), Status::kFrame), 2)
          << "byte " << i << " bit " << bit;
      ASSERT_EQ(s.front(), Status::kFrame);
      EXPECT_EQ(s.back(), Status::kFrame);
      EXPECT_EQ(d.headers.back().sequence, 41);
      EXPECT_EQ(d.bodies.back(), ack_body(0xBEEF));
      const auto errors = static_cast<std::uint32_t>(s.size() - 2);
      EXPECT_GE(errors, 1u) << "byte " << i << " bit " << bit;
      EXPECT_EQ(d.decoder.counters().errors(), errors);
    }
  }
  EXPECT_EQ(flips, static_cast<int>(bad.size()) * 8);
}

TEST(FrameDecoder, TruncatedFramesAreRejectedAsBadCobsOrTruncated) {
  const Bytes full = frame_bytes(MessageType::kTelemetry, 7, telemetry_like_body());
  int truncated = 0;
  int bad_cobs = 0;
  // Cut after k bytes of COBS data (the leading delimiter stays), close it early.
  for (std::size_t k = 1; k + 2 < full.size(); ++k) {
    Bytes cut(full.begin(), full.begin() + 1 + static_cast<std::ptrdiff_t>(k));
    cut.push_back(0x00);
    TestDecoder d;
    const std::vector<Status> s = d.feed(concat({cut, good_frame(8)}));
    ASSERT_EQ(s.size(), 2u) << "cut at " << k;
    EXPECT_TRUE(s[0] == Status::kTruncated || s[0] == Status::kBadCobs) << to_string(s[0]);
    truncated += s[0] == Status::kTruncated;
    bad_cobs += s[0] == Status::kBadCobs;
    EXPECT_EQ(s[1], Status::kFrame);
    EXPECT_EQ(d.decoder.counters().truncated + d.decoder.counters().bad_cobs, 1u);
  }
  EXPECT_GT(truncated, 0);  // cuts at a block boundary
  EXPECT_GT(bad_cobs, 0);   // cuts inside a block
  // Shorter than header + CRC.
  TestDecoder d;
  EXPECT_EQ(d.feed(frame_of_payload({0x01, 0x12, 0x00})),
            (std::vector<Status>{Status::kTruncated}));
}

TEST(FrameDecoder, OversizedFramesAreRejectedOnceAndSkipped) {
  TestDecoder d;
  Bytes flood(kMaxPayloadBytes + 100, 0x5A);  // no delimiter for 366 bytes
  const std::vector<Status> s = d.feed(concat({{0x00}, flood, {0x00}, good_frame(3)}));
  EXPECT_EQ(s, (std::vector<Status>{Status::kTooLong, Status::kFrame}));
  EXPECT_EQ(d.decoder.counters().too_long, 1u);
  EXPECT_EQ(d.decoder.counters().errors(), 1u);

  // The encoder refuses bodies over kMaxBodyBytes.
  Bytes big(kMaxBodyBytes + 1, 1);
  Bytes out(2 * kMaxFrameBytes);
  EXPECT_EQ(
      encode_frame(MessageType::kTableChunk, 0, big.data(), big.size(), out.data(), out.size())
          .status,
      Status::kTooLong);

  // A header claiming more than kMaxBodyBytes, with a CRC that holds.
  TestDecoder d2;
  EXPECT_EQ(d2.feed(frame_of_payload(raw_payload(1, 0x12, 0, 300, ack_body(1)))),
            (std::vector<Status>{Status::kBadLength}));

  // A decoder given a small buffer takes only what fits.
  std::array<std::uint8_t, 12> small{};
  FrameDecoder tiny(small.data(), small.size());
  Status last = Status::kNeedMore;
  int too_long = 0;
  for (std::uint8_t b : frame_bytes(MessageType::kTelemetry, 1, telemetry_like_body())) {
    last = tiny.push(b);
    too_long += last == Status::kTooLong;
  }
  EXPECT_EQ(too_long, 1);
  EXPECT_EQ(last, Status::kNeedMore);
  for (std::uint8_t b : good_frame(2)) last = tiny.push(b);
  EXPECT_EQ(last, Status::kFrame);
}

TEST(FrameDecoder, WrongCrcVersionTypeAndLengthAreNamedAndCounted) {
  Bytes wrong_crc = raw_payload(1, 0x12, 5, 2, ack_body(9));
  wrong_crc.back() ^= 0x80;
  const Bytes stream = concat({
      frame_of_payload(wrong_crc),
      frame_of_payload(raw_payload(2, 0x12, 6, 2, ack_body(9))),    // version 2
      frame_bytes(static_cast<MessageType>(0x7F), 7, ack_body(9)),  // no such type
      frame_bytes(MessageType::kAck, 8, {1, 2, 3}),                 // ack has 2 bytes
      frame_of_payload(raw_payload(1, 0x12, 9, 2, {1, 2, 3})),      // header says 2, body has 3
      frame_of_payload(raw_payload(1, 0x12, 10, 4, {1, 2})),        // header says 4, body has 2
      good_frame(11),
  });
  TestDecoder d;
  EXPECT_EQ(d.feed(stream),
            (std::vector<Status>{Status::kBadCrc, Status::kBadVersion, Status::kUnknownType,
                                 Status::kBadLength, Status::kBadLength, Status::kTruncated,
                                 Status::kFrame}));
  const DecoderCounters& c = d.decoder.counters();
  EXPECT_EQ(c.bad_crc, 1u);
  EXPECT_EQ(c.bad_version, 1u);
  EXPECT_EQ(c.unknown_type, 1u);
  EXPECT_EQ(c.bad_length, 2u);
  EXPECT_EQ(c.truncated, 1u);
  EXPECT_EQ(c.frames, 1u);
  EXPECT_EQ(c.errors(), 6u);
  // Only frames whose CRC was checked and held (7, 8) set the sequence; 9 and
  // 10 were refused on their lengths first, so 11 shows a gap of two.
  EXPECT_EQ(c.sequence_gaps, 1u);
  EXPECT_EQ(c.dropped_frames, 2u);
  for (int s = 0; s <= static_cast<int>(Status::kBufferTooSmall); ++s)
    EXPECT_STRNE(to_string(static_cast<Status>(s)), "unknown status");
}

TEST(FrameDecoder, GarbageBetweenFramesIsCountedAndNeverHidesAFrame) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> byte(0, 255);
  TestDecoder d;
  std::size_t error_statuses = 0;
  for (std::uint16_t seq = 0; seq < 200; ++seq) {
    Bytes garbage(1 + seq % 37);
    for (auto& b : garbage) b = static_cast<std::uint8_t>(byte(rng));
    garbage.back() = 0x00;  // at least one garbage "frame" ends here
    const std::vector<Status> s = d.feed(concat({good_frame(seq), garbage}));
    ASSERT_GE(s.size(), 1u);
    EXPECT_EQ(s[0], Status::kFrame) << "frame " << seq;
    EXPECT_EQ(std::count(s.begin() + 1, s.end(), Status::kFrame), 0);
    error_statuses += s.size() - 1;
  }
  EXPECT_EQ(d.decoder.counters().frames, 200u);
  EXPECT_EQ(d.decoder.counters().errors(), error_statuses);
  EXPECT_GT(error_statuses, 100u);
  EXPECT_EQ(d.decoder.counters().sequence_gaps, 0u);
}

TEST(FrameDecoder, SequenceGapsCountDroppedFramesAcrossTheWrap) {
  TestDecoder d;
  for (std::uint16_t seq : {65530, 65531, 65534, 65535, 0, 1, 5, 6, 2, 3}) d.feed(good_frame(seq));
  const DecoderCounters& c = d.decoder.counters();
  EXPECT_EQ(c.frames, 10u);
  EXPECT_EQ(c.sequence_gaps, 2u);      // 65531 → 65534, 1 → 5
  EXPECT_EQ(c.dropped_frames, 5u);     // 2 + 3
  EXPECT_EQ(c.sequence_restarts, 1u);  // 6 → 2
  // The peer restarts at 0 (its hello): the decoder is told so; 1 follows
  // without a gap, 50 is one of 48.
  d.feed(good_frame(0));
  EXPECT_EQ(c.sequence_restarts, 2u);  // 3 → 0
  d.decoder.restart_sequence(0);
  d.feed(good_frame(1));
  EXPECT_EQ(c.sequence_gaps, 2u);
  d.feed(good_frame(50));
  EXPECT_EQ(c.sequence_gaps, 3u);
  EXPECT_EQ(c.dropped_frames, 5u + 48u);
  d.decoder.reset_counters();
  EXPECT_EQ(d.decoder.counters().frames, 0u);
}

TEST(FrameDecoder, ResetFrameDropsAPartialFrame) {
  TestDecoder d;
  const Bytes frame = good_frame(1);
  d.feed(Bytes(frame.begin(), frame.begin() + 5));
  d.decoder.reset_frame();
  const Bytes rest(frame.begin() + 5, frame.end());
  const std::vector<Status> s = d.feed(concat({rest, good_frame(2)}));
  // The tail alone is not a frame, and after a reset it is no error either.
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0], Status::kFrame);
  EXPECT_EQ(d.headers.back().sequence, 2);
  EXPECT_EQ(d.decoder.counters().errors(), 0u);
  EXPECT_EQ(d.decoder.counters().bytes_before_sync, rest.size() - 1);  // less its delimiter
}

TEST(FrameDecoder, JoiningMidStreamSkipsTheTailOfAFrameWithoutAnError) {
  // The studio opens a port the board has been writing to: it may begin in
  // the middle of a frame, even in the middle of a COBS block.
  const Bytes frame = frame_bytes(MessageType::kTelemetry, 7, telemetry_like_body());
  for (std::size_t cut = 2; cut < frame.size(); ++cut) {  // cut 1: a whole frame
    TestDecoder d;
    const Bytes tail(frame.begin() + static_cast<std::ptrdiff_t>(cut), frame.end());
    const std::vector<Status> s = d.feed(concat({tail, good_frame(8), good_frame(9)}));
    ASSERT_EQ(s.size(), 2u) << "cut at " << cut;
    EXPECT_EQ(s[0], Status::kFrame);
    EXPECT_EQ(d.headers.front().sequence, 8);
    EXPECT_EQ(d.decoder.counters().errors(), 0u) << "cut at " << cut;
    EXPECT_EQ(d.decoder.counters().bytes_before_sync, tail.size() - 1) << "cut at " << cut;
    // Synchronised now: the same tail is an error from here on.
    const std::vector<Status> again = d.feed(concat({Bytes{0x00}, tail}));
    if (tail.size() > 1) {
      ASSERT_EQ(again.size(), 1u) << "cut at " << cut;
      EXPECT_NE(again[0], Status::kFrame);
      EXPECT_EQ(d.decoder.counters().errors(), 1u);
    }
  }
}

TEST(FrameDecoder, AWholeFrameBeforeTheFirstDelimiterStillDecodes) {
  // A frame whose leading delimiter was lost (or a sender that writes none).
  const Bytes frame = good_frame(3);
  TestDecoder d;
  const std::vector<Status> s = d.feed(Bytes(frame.begin() + 1, frame.end()));
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0], Status::kFrame);
  EXPECT_EQ(d.decoder.counters().bytes_before_sync, 0u);
}

TEST(FrameDecoder, AnOverlongTailBeforeTheFirstDelimiterIsNoError) {
  TestDecoder d;
  const Bytes noise(3 * kMaxFrameBytes, 0x41);
  const std::vector<Status> s = d.feed(concat({noise, good_frame(4)}));
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0], Status::kFrame);
  EXPECT_EQ(d.decoder.counters().errors(), 0u);
  EXPECT_EQ(d.decoder.counters().bytes_before_sync, noise.size());
}

TEST(FrameEncoder, ASmallBufferIsRefusedAndNeverOverrun) {
  const Bytes body = telemetry_like_body();
  const Bytes full = frame_bytes(MessageType::kTelemetry, 1, body);
  for (std::size_t capacity = 0; capacity < full.size(); ++capacity) {
    Bytes out(capacity + 16, 0xEE);
    const EncodeResult r =
        encode_frame(MessageType::kTelemetry, 1, body.data(), body.size(), out.data(), capacity);
    EXPECT_EQ(r.status, Status::kBufferTooSmall) << capacity;
    EXPECT_TRUE(std::all_of(out.begin() + static_cast<std::ptrdiff_t>(capacity), out.end(),
                            [](std::uint8_t b) { return b == 0xEE; }))
        << capacity;
  }
  Bytes out(full.size());
  const EncodeResult r =
      encode_frame(MessageType::kTelemetry, 1, body.data(), body.size(), out.data(), out.size());
  EXPECT_EQ(r.status, Status::kOk);
  EXPECT_EQ(out, full);
  EXPECT_LE(full.size(), kMaxFrameBytes);
}

TEST(FrameDecoder, ALongRandomStreamNeverCrashesNorYieldsABadFrame) {
  // Seeded garbage, denser in zeros than uniform bytes (short "frames"),
  // with good frames and bit-flipped frames mixed in.
  std::mt19937 rng(20240607);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> pick(0, 15);
  TestDecoder d;
  std::uint32_t good_sent = 0;
  std::uint32_t frames_seen = 0;
  const std::size_t chunks = 20000;
  for (std::size_t n = 0; n < chunks; ++n) {
    Bytes chunk;
    const int kind = pick(rng);
    if (kind == 0) {
      chunk = good_frame(static_cast<std::uint16_t>(n));
      ++good_sent;
    } else if (kind == 1) {
      chunk = good_frame(static_cast<std::uint16_t>(n));
      chunk[1 + static_cast<std::size_t>(byte(rng)) % (chunk.size() - 2)] ^=
          static_cast<std::uint8_t>(1 + byte(rng) % 255);
    } else {
      chunk.resize(1 + static_cast<std::size_t>(byte(rng)));
      for (auto& b : chunk) b = static_cast<std::uint8_t>(pick(rng) == 0 ? 0 : byte(rng));
    }
    for (std::uint8_t b : chunk) {
      if (d.decoder.push(b) != Status::kFrame) continue;
      ++frames_seen;
      const Frame& f = d.decoder.frame();
      // The frame's CRC must hold over the bytes in the caller's buffer.
      const std::size_t covered = kHeaderBytes + f.header.body_length;
      std::uint32_t stored = 0;
      for (int k = 0; k < 4; ++k)
        stored |= static_cast<std::uint32_t>(d.buffer[covered + static_cast<std::size_t>(k)])
                  << (8 * k);
      ASSERT_EQ(sensing::crc32(d.buffer.data(), covered), stored);
      ASSERT_TRUE(is_known_type(static_cast<std::uint8_t>(f.header.type)));
      ASSERT_TRUE(body_length_ok(f.header.type, f.header.body_length));
      ASSERT_EQ(f.body, d.buffer.data() + kHeaderBytes);
    }
  }
  // Every good frame sent arrives: the leading delimiter cuts it loose from the garbage.
  EXPECT_GE(frames_seen, good_sent);
  EXPECT_EQ(frames_seen, d.decoder.counters().frames);
  EXPECT_GT(good_sent, 1000u);
  EXPECT_GT(d.decoder.counters().errors(), 10000u);
}

}  // namespace
}  // namespace ropegrip::protocol
