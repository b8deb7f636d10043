// libFuzzer target of the protocol decoder (docs/protocol.md §6). Any byte
// stream: no crash, no hang, every status counted, and every frame the
// decoder returns has a CRC that holds, decodes or is refused by status, and
// re-encodes to the same bytes.
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/protocol/messages.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace {

using namespace ropegrip::protocol;

void require(bool condition) {
  if (!condition) __builtin_trap();
}

template <class Message>
void check_message_frame(const Frame& frame) {
  Message message;
  const Status status = decode_message(frame, &message);
  require(status == Status::kOk || status == Status::kBadValue);
  if (status != Status::kOk) return;
  // The body re-encodes byte-exactly, and so does the whole frame.
  std::array<std::uint8_t, kMaxBodyBytes> body{};
  const EncodeResult b = encode_body(message, body.data(), body.size());
  require(b.status == Status::kOk && b.size == frame.header.body_length);
  require(std::memcmp(body.data(), frame.body, b.size) == 0);
  std::array<std::uint8_t, kMaxFrameBytes> wire{};
  const EncodeResult w = encode_message(message, frame.header.sequence, wire.data(), wire.size());
  require(w.status == Status::kOk);
  std::array<std::uint8_t, kMaxPayloadBytes> buffer{};
  FrameDecoder again(buffer.data(), buffer.size());
  Status last = Status::kNeedMore;
  for (std::size_t i = 0; i < w.size; ++i) last = again.push(wire[i]);
  require(last == Status::kFrame);
  require(again.frame().header.body_length == frame.header.body_length);
  require(std::memcmp(again.frame().body, frame.body, b.size) == 0);
}

void check_frame(const Frame& frame) {
  switch (frame.header.type) {
    case MessageType::kHello:
      return check_message_frame<Hello>(frame);
    case MessageType::kStartGrasp:
      return check_message_frame<StartGrasp>(frame);
    case MessageType::kStop:
      return check_message_frame<Stop>(frame);
    case MessageType::kOpen:
      return check_message_frame<Open>(frame);
    case MessageType::kGetParam:
      return check_message_frame<GetParam>(frame);
    case MessageType::kSetParam:
      return check_message_frame<SetParam>(frame);
    case MessageType::kParamValue:
      return check_message_frame<ParamValue>(frame);
    case MessageType::kTableChunk:
      return check_message_frame<TableChunk>(frame);
    case MessageType::kTableCommit:
      return check_message_frame<TableCommit>(frame);
    case MessageType::kTelemetry:
      return check_message_frame<Telemetry>(frame);
    case MessageType::kEvent:
      return check_message_frame<Event>(frame);
    case MessageType::kAck:
      return check_message_frame<Ack>(frame);
    case MessageType::kNack:
      return check_message_frame<Nack>(frame);
    case MessageType::kHilSensorSample:
      return check_message_frame<HilSensorSample>(frame);
    case MessageType::kHilStepPosition:
      return check_message_frame<HilStepPosition>(frame);
    case MessageType::kClearFault:
      return check_message_frame<ClearFault>(frame);
    case MessageType::kPlantTruth:
      return check_message_frame<PlantTruth>(frame);
  }
  require(false);  // the decoder returned a type it does not know
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::array<std::uint8_t, kMaxPayloadBytes> buffer{};
  FrameDecoder decoder(buffer.data(), buffer.size());
  std::uint32_t frames = 0;
  std::uint32_t errors = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const Status status = decoder.push(data[i]);
    if (status == Status::kNeedMore) continue;
    if (status != Status::kFrame) {
      require(status >= Status::kBadCrc && status <= Status::kBadLength);
      ++errors;
      continue;
    }
    ++frames;
    const Frame& frame = decoder.frame();
    const std::size_t covered = kHeaderBytes + frame.header.body_length;
    std::uint32_t stored = 0;
    for (std::size_t k = 0; k < kCrcBytes; ++k)
      stored |= static_cast<std::uint32_t>(buffer[covered + k]) << (8 * k);
    require(ropegrip::sensing::crc32(buffer.data(), covered) == stored);
    require(frame.header.version == kProtocolVersion);
    check_frame(frame);
  }
  require(decoder.counters().frames == frames);
  require(decoder.counters().errors() == errors);
  return 0;
}
