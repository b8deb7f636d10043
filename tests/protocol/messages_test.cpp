// Messages: every type round-trips through a frame byte-exactly, bodies of
// the wrong length and out-of-range values are refused by status, and the
// golden frames of docs/protocol.md §5 are what the encoder writes.
#include "ropegrip/protocol/messages.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>

#include "stream_helpers.hpp"

namespace ropegrip::protocol {
namespace {

using testing::Bytes;
using testing::TestDecoder;

Hello golden_hello() {
  Hello m;
  std::strcpy(m.firmware_version.data(), "ropegrip-0.1.0");
  m.capabilities =
      kCapabilityTableUpload | kCapabilityPaperMethod | kCapabilityModelMethod | kCapabilityHil;
  return m;
}

Telemetry golden_telemetry() {
  Telemetry m;
  m.time_us = 1000000;
  m.state = GripperState::kHolding;
  m.microsteps = 12800;
  m.fingers[0] = {2048,  1,      13, 21.5f, 10.0f, 0.875f, kFingerFlagComplete | kFingerFlagObject,
                  0.25f, 0.0625f};
  m.fingers[1] = {2100, 1, 11, 35.25f, 9.5f, 0.75f, kFingerFlagComplete, 0.0f, 0.0f};
  m.fingers[2] = {1999, 0, 0, 0.0f, 0.0f, 0.0f, kFingerFlagSensorFault, 0.0f, 0.0f};
  return m;
}

PlantTruth golden_truth() {
  PlantTruth m;
  m.time_us = 1000000;
  m.plant_microsteps = 5400;
  m.fingers[0] = {10.25f, 10.0f, 21.5f, 1};
  m.fingers[1] = {9.75f, 9.5f, 35.25f, 1};
  m.fingers[2] = {0.0625f, 0.0f, 0.0f, 0};
  return m;
}

TableChunk full_chunk() {
  TableChunk m;
  m.offset = 400;
  m.total_bytes = 5720;
  m.data_bytes = kMaxTableChunkBytes;
  for (std::size_t i = 0; i < kMaxTableChunkBytes; ++i)
    m.data[i] = static_cast<std::uint8_t>(7 * i);
  return m;
}

// One valid sample of every message type.
auto all_samples() {
  TableChunk last_byte;
  last_byte.offset = 5719;
  last_byte.total_bytes = 5720;
  last_byte.data_bytes = 1;
  last_byte.data[0] = 0x42;
  return std::make_tuple(golden_hello(), StartGrasp{GraspMode::kToForceLimit, -1200, 10.0f, 2.5f},
                         StartGrasp{GraspMode::kToStepTarget, 51200, 0.0f, 4.0f}, Stop{}, Open{},
                         GetParam{0x0102}, SetParam{7, -3.25f}, ParamValue{7, 1e-3f}, full_chunk(),
                         last_byte, TableCommit{5720, 0xDEADBEEFu}, golden_telemetry(),
                         Event{EventKind::kContact, 2, 0, 4294967295u},
                         Event{EventKind::kFault, kNoFinger, 0x0203, 123456}, Ack{0xFFFF},
                         Nack{42, NackReason::kTableInvalid},
                         HilSensorSample{999, {0, 4095, 2048}, kSwitchOpenLimit},
                         HilStepPosition{1000, -32000}, ClearFault{}, golden_truth());
}

template <class Message>
Bytes body_of(const Message& m) {
  Bytes out(kMaxBodyBytes);
  const EncodeResult r = encode_body(m, out.data(), out.size());
  EXPECT_EQ(r.status, Status::kOk);
  out.resize(r.size);
  return out;
}

template <class Message>
Bytes frame_of(const Message& m, std::uint16_t sequence) {
  Bytes out(kMaxFrameBytes);
  const EncodeResult r = encode_message(m, sequence, out.data(), out.size());
  EXPECT_EQ(r.status, Status::kOk);
  out.resize(r.size);
  return out;
}

template <class Message>
void expect_round_trip(const Message& m, std::uint16_t sequence) {
  SCOPED_TRACE(static_cast<int>(Message::kType));
  const Bytes frame = frame_of(m, sequence);
  TestDecoder d;
  ASSERT_EQ(d.feed(frame), (std::vector<Status>{Status::kFrame}));
  const Frame& f = d.decoder.frame();
  EXPECT_EQ(f.header.type, Message::kType);
  EXPECT_EQ(f.header.sequence, sequence);
  EXPECT_EQ(f.header.body_length, body_size(m));
  Message decoded;
  ASSERT_EQ(decode_message(f, &decoded), Status::kOk);
  // Byte-exact both ways: the body on the wire, and the decoded message re-encoded.
  EXPECT_EQ(d.bodies[0], body_of(m));
  EXPECT_EQ(body_of(decoded), body_of(m));
  EXPECT_EQ(frame_of(decoded, sequence), frame);
}

TEST(Messages, EveryTypeRoundTripsThroughAFrame) {
  std::uint16_t sequence = 65530;  // across the wrap
  std::apply([&](const auto&... m) { (expect_round_trip(m, sequence++), ...); }, all_samples());
  EXPECT_EQ(sequence, static_cast<std::uint16_t>(65530 + 20));
}

TEST(Messages, FieldsSurviveTheRoundTrip) {
  TestDecoder d;
  d.feed(frame_of(golden_telemetry(), 3));
  Telemetry t;
  ASSERT_EQ(decode_message(d.decoder.frame(), &t), Status::kOk);
  EXPECT_EQ(t.time_us, 1000000u);
  EXPECT_EQ(t.state, GripperState::kHolding);
  EXPECT_EQ(t.microsteps, 12800);
  EXPECT_EQ(t.fingers[1].node, 11);
  EXPECT_EQ(t.fingers[1].position_mm, 35.25f);
  EXPECT_EQ(t.fingers[0].force_n, 10.0f);
  EXPECT_EQ(t.fingers[2].flags, kFingerFlagSensorFault);

  d.feed(frame_of(full_chunk(), 4));
  TableChunk c;
  ASSERT_EQ(decode_message(d.decoder.frame(), &c), Status::kOk);
  EXPECT_EQ(c.data_bytes, kMaxTableChunkBytes);
  EXPECT_EQ(c.data[199], static_cast<std::uint8_t>(7 * 199));
  EXPECT_EQ(d.decoder.frame().header.body_length, 208);

  d.feed(frame_of(golden_hello(), 5));
  Hello h;
  ASSERT_EQ(decode_message(d.decoder.frame(), &h), Status::kOk);
  EXPECT_STREQ(h.firmware_version.data(), "ropegrip-0.1.0");
  EXPECT_EQ(h.capabilities, 0x0Fu);
  // Another type is named, not misread.
  Telemetry other;
  EXPECT_EQ(decode_message(d.decoder.frame(), &other), Status::kWrongType);
}

TEST(Messages, BodyLengthMustBeExact) {
  auto check = [](const auto& message) {
    using Message = std::decay_t<decltype(message)>;
    if constexpr (Message::kType != MessageType::kTableChunk) {
      Bytes body = body_of(message);
      EXPECT_TRUE(body_length_ok(Message::kType, body.size()));
      Message out;
      body.push_back(0);
      EXPECT_EQ(decode_body(body.data(), body.size(), &out), Status::kBadLength);
      EXPECT_FALSE(body_length_ok(Message::kType, body.size()));
      if (body.size() >= 2) {
        EXPECT_EQ(decode_body(body.data(), body.size() - 2, &out), Status::kBadLength);
        EXPECT_FALSE(body_length_ok(Message::kType, body.size() - 2));
      }
    }
  };
  std::apply([&](const auto&... m) { (check(m), ...); }, all_samples());
  Bytes chunk = body_of(full_chunk());
  chunk.push_back(0);
  TableChunk out;
  EXPECT_EQ(decode_body(chunk.data(), chunk.size(), &out), Status::kBadLength);
  EXPECT_EQ(decode_body(chunk.data(), 8, &out), Status::kBadLength);
  EXPECT_EQ(decode_body(chunk.data(), 9, &out), Status::kOk);
  EXPECT_EQ(out.data_bytes, 1);
  // table_chunk: 1 … 200 data bytes after its 8-byte head.
  EXPECT_FALSE(body_length_ok(MessageType::kTableChunk, 8));
  EXPECT_TRUE(body_length_ok(MessageType::kTableChunk, 9));
  EXPECT_TRUE(body_length_ok(MessageType::kTableChunk, 208));
  EXPECT_FALSE(body_length_ok(MessageType::kTableChunk, 209));
  EXPECT_FALSE(body_length_ok(MessageType::kStop, 1));
  EXPECT_FALSE(is_known_type(0x00));
  EXPECT_FALSE(is_known_type(0xFF));
}

// Poke one byte of a valid body: decode refuses it and leaves *out alone.
template <class Message>
void expect_refused(const Message& valid, std::size_t offset, std::initializer_list<int> bytes) {
  Bytes body = body_of(valid);
  std::size_t i = offset;
  for (int b : bytes) body[i++] = static_cast<std::uint8_t>(b);
  Message out = valid;
  EXPECT_EQ(decode_body(body.data(), body.size(), &out), Status::kBadValue)
      << static_cast<int>(Message::kType) << " offset " << offset;
  EXPECT_EQ(body_of(out), body_of(valid));
}

TEST(Messages, OutOfRangeValuesAreRefusedByStatus) {
  const StartGrasp grasp{GraspMode::kToForceLimit, 100, 10.0f, 2.0f};
  expect_refused(grasp, 0, {3});                       // mode
  expect_refused(grasp, 5, {0x00, 0x00, 0xC0, 0x7F});  // force limit NaN
  expect_refused(grasp, 9, {0x00, 0x00, 0x80, 0xFF});  // speed −inf
  const Telemetry t = golden_telemetry();
  expect_refused(t, 4, {7});                                 // state
  expect_refused(t, 9 + 2, {2});                             // finger 0 contact
  expect_refused(t, 9 + 26 + 9, {0x00, 0x00, 0xC0, 0x7F});   // finger 1 force NaN
  expect_refused(t, 9 + 52 + 13, {0x00, 0x00, 0x80, 0x7F});  // finger 2 confidence +inf
  expect_refused(t, 9 + 18, {0x00, 0x00, 0xC0, 0x7F});       // finger 0 compliance NaN
  expect_refused(t, 9 + 22, {0x00, 0x00, 0x80, 0xBF});       // finger 0 sigma −1
  const Event e{EventKind::kLimit, 1, 3, 10};
  expect_refused(e, 0, {3});  // kind
  expect_refused(e, 1, {3});  // finger 3 of 3
  expect_refused(Nack{1, NackReason::kBusy}, 2, {7});
  expect_refused(SetParam{1, 1.0f}, 2, {0x00, 0x00, 0xC0, 0x7F});
  expect_refused(ParamValue{1, 1.0f}, 2, {0x00, 0x00, 0xC0, 0x7F});
  expect_refused(golden_hello(), 1 + 15, {'x'});  // padding after the NUL must be zero
}

TEST(Messages, HelloStringsAndTableRangesAreChecked) {
  Hello h = golden_hello();
  Bytes body = body_of(h);
  body[1 + 15] = 'x';  // bytes after the NUL must stay zero
  Hello out;
  EXPECT_EQ(decode_body(body.data(), body.size(), &out), Status::kBadValue);
  h.firmware_version.fill('a');  // 17 chars: no room for the NUL
  EXPECT_EQ(encode_message(h, 0, Bytes(kMaxFrameBytes).data(), kMaxFrameBytes).status,
            Status::kBadValue);
  h.firmware_version[kFirmwareVersionBytes] = '\0';  // exactly 16: fine
  Bytes frame(kMaxFrameBytes);
  EXPECT_EQ(encode_message(h, 0, frame.data(), frame.size()).status, Status::kOk);

  TableChunk c = full_chunk();
  c.offset = c.total_bytes - kMaxTableChunkBytes + 1;  // runs past the end
  EXPECT_EQ(check_message(c), Status::kBadValue);
  c.offset = c.total_bytes - kMaxTableChunkBytes;
  EXPECT_EQ(check_message(c), Status::kOk);
  c.offset = 0xFFFFFFFFu;  // offset + size would wrap
  EXPECT_EQ(check_message(c), Status::kBadValue);
  c = full_chunk();
  c.data_bytes = 0;
  EXPECT_EQ(check_message(c), Status::kBadValue);
  expect_refused(full_chunk(), 0, {0xFF, 0xFF, 0x00, 0x00});  // offset 65535 > total
  EXPECT_EQ(check_message(TableCommit{0, 1}), Status::kBadValue);
  EXPECT_EQ(check_message(HilSensorSample{0, {1, 2, 3}, 0x02}),
            Status::kBadValue);  // unknown switch
  PlantTruth truth = golden_truth();
  truth.fingers[1].in_contact = 2;
  EXPECT_EQ(check_message(truth), Status::kBadValue);
  truth = golden_truth();
  truth.fingers[2].true_force_n = std::numeric_limits<float>::infinity();
  EXPECT_EQ(check_message(truth), Status::kBadValue);
  Telemetry homing = golden_telemetry();
  homing.state = GripperState::kHoming;
  EXPECT_EQ(check_message(homing), Status::kOk);
  homing.state = static_cast<GripperState>(7);
  EXPECT_EQ(check_message(homing), Status::kBadValue);

  // The encoder refuses what the decoder would.
  StartGrasp g{static_cast<GraspMode>(9), 0, 1.0f, 1.0f};
  EXPECT_EQ(encode_message(g, 0, frame.data(), frame.size()).status, Status::kBadValue);
  Bytes small(3);
  EXPECT_EQ(encode_body(golden_telemetry(), small.data(), small.size()).status,
            Status::kBufferTooSmall);
}

// docs/protocol.md §5: hello, sequence 0.
const Bytes kGoldenHelloFrame = {0x00, 0x03, 0x01, 0x01, 0x01, 0x02, 0x15, 0x10, 0x01,
                                 0x72, 0x6f, 0x70, 0x65, 0x67, 0x72, 0x69, 0x70, 0x2d,
                                 0x30, 0x2e, 0x31, 0x2e, 0x30, 0x01, 0x02, 0x0f, 0x01,
                                 0x01, 0x05, 0xc6, 0x0e, 0x9b, 0xdd, 0x00};

// docs/protocol.md §5: telemetry, sequence 7.
const Bytes kGoldenTelemetryFrame = {
    0x00, 0x04, 0x01, 0x10, 0x07, 0x02, 0x57, 0x04, 0x40, 0x42, 0x0f, 0x02, 0x03, 0x02, 0x32,
    0x01, 0x01, 0x04, 0x08, 0x01, 0x0d, 0x01, 0x01, 0x03, 0xac, 0x41, 0x01, 0x03, 0x20, 0x41,
    0x01, 0x04, 0x60, 0x3f, 0x0c, 0x01, 0x03, 0x80, 0x3e, 0x01, 0x07, 0x80, 0x3d, 0x34, 0x08,
    0x01, 0x0b, 0x01, 0x01, 0x03, 0x0d, 0x42, 0x01, 0x03, 0x18, 0x41, 0x01, 0x04, 0x40, 0x3f,
    0x04, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x03, 0xcf, 0x07, 0x01, 0x01, 0x01, 0x01,
    0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x02, 0x01, 0x01, 0x01, 0x01,
    0x01, 0x01, 0x01, 0x01, 0x05, 0xa3, 0xa4, 0xb2, 0xce, 0x00};

TEST(Messages, GoldenFramesMatchTheDocument) {
  EXPECT_EQ(frame_of(golden_hello(), 0), kGoldenHelloFrame);
  EXPECT_EQ(frame_of(golden_telemetry(), 7), kGoldenTelemetryFrame);
  // And the golden bytes decode back to the messages.
  TestDecoder d;
  ASSERT_EQ(d.feed(kGoldenTelemetryFrame), (std::vector<Status>{Status::kFrame}));
  Telemetry t;
  ASSERT_EQ(decode_message(d.decoder.frame(), &t), Status::kOk);
  EXPECT_EQ(body_of(t), body_of(golden_telemetry()));
  EXPECT_EQ(body_size(t), 87u);
  EXPECT_EQ(body_size(golden_hello()), 21u);
}

// The hex bytes of the code block after "<!-- golden: NAME -->" in docs/protocol.md.
Bytes golden_from_doc(const std::string& name) {
  std::ifstream file(std::string(ROPEGRIP_SOURCE_DIR) + "/docs/protocol.md");
  std::stringstream text;
  text << file.rdbuf();
  const std::string doc = text.str();
  const std::size_t marker = doc.find("<!-- golden: " + name + " -->");
  if (marker == std::string::npos) return {};
  const std::size_t begin = doc.find("```text\n", marker);
  const std::size_t end = doc.find("```", begin + 8);
  if (begin == std::string::npos || end == std::string::npos) return {};
  std::istringstream hex(doc.substr(begin + 8, end - begin - 8));
  Bytes bytes;
  std::string token;
  while (hex >> token) bytes.push_back(static_cast<std::uint8_t>(std::stoul(token, nullptr, 16)));
  return bytes;
}

TEST(Messages, TheDocumentCarriesTheGoldenFrames) {
  EXPECT_EQ(golden_from_doc("hello"), kGoldenHelloFrame);
  EXPECT_EQ(golden_from_doc("telemetry"), kGoldenTelemetryFrame);
}

Bytes file_bytes(const std::string& relative) {
  std::ifstream file(std::string(ROPEGRIP_SOURCE_DIR) + "/" + relative, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
}

// The fuzzer's seeds are today's golden frames: a seed of an older body
// length is refused at its first check and seeds nothing past it (the
// telemetry seeds were 63-byte bodies after the body grew to 87).
TEST(Messages, TheFuzzCorpusSeedsAreTheGoldenFrames) {
  EXPECT_EQ(file_bytes("fuzz/corpus/golden_hello.bin"), kGoldenHelloFrame);
  EXPECT_EQ(file_bytes("fuzz/corpus/golden_telemetry.bin"), kGoldenTelemetryFrame);
  Bytes two = kGoldenHelloFrame;
  for (std::uint8_t b : {0x13, 0x37, 0xff, 0x00}) two.push_back(b);
  two.insert(two.end(), kGoldenTelemetryFrame.begin(), kGoldenTelemetryFrame.end());
  EXPECT_EQ(file_bytes("fuzz/corpus/two_frames_with_garbage.bin"), two);
}

TEST(Messages, TheBodySizesAreTheDocumentedOnes) {
  EXPECT_EQ(body_size(StartGrasp{}), 13u);
  EXPECT_EQ(body_size(Stop{}), 0u);
  EXPECT_EQ(body_size(Open{}), 0u);
  EXPECT_EQ(body_size(GetParam{}), 2u);
  EXPECT_EQ(body_size(SetParam{}), 6u);
  EXPECT_EQ(body_size(ParamValue{}), 6u);
  EXPECT_EQ(body_size(full_chunk()), 208u);
  EXPECT_EQ(body_size(TableCommit{}), 8u);
  EXPECT_EQ(body_size(Event{}), 8u);
  EXPECT_EQ(body_size(Ack{}), 2u);
  EXPECT_EQ(body_size(Nack{}), 3u);
  EXPECT_EQ(body_size(HilSensorSample{}), 11u);
  EXPECT_EQ(body_size(ClearFault{}), 0u);
  EXPECT_EQ(body_size(PlantTruth{}), 47u);
  EXPECT_EQ(body_size(HilStepPosition{}), 8u);
  // The largest frame fits kMaxFrameBytes.
  EXPECT_LE(frame_of(full_chunk(), 0).size(), kMaxFrameBytes);
}

}  // namespace
}  // namespace ropegrip::protocol
