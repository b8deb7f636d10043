#include "ropegrip/protocol/messages.hpp"

#include <cstring>

#include "ropegrip/common/little_endian.hpp"

namespace ropegrip::protocol {
namespace {

// One description of each body layout (docs/protocol.md §4), walked by the
// writer, the reader and the size count alike, so they cannot disagree.
template <class V>
void visit(Hello& m, V& v) {
  v(m.protocol_version);
  for (std::size_t i = 0; i < kFirmwareVersionBytes; ++i) v(m.firmware_version[i]);
  v(m.capabilities);
}
template <class V>
void visit(StartGrasp& m, V& v) {
  v(m.mode);
  v(m.target_microsteps);
  v(m.force_limit_n);
  v(m.speed_mm_per_s);
}
template <class V>
void visit(Stop&, V&) {}
template <class V>
void visit(Open&, V&) {}
template <class V>
void visit(ClearFault&, V&) {}
template <class V>
void visit(GetParam& m, V& v) {
  v(m.param_id);
}
template <class V>
void visit(SetParam& m, V& v) {
  v(m.param_id);
  v(m.value);
}
template <class V>
void visit(ParamValue& m, V& v) {
  v(m.param_id);
  v(m.value);
}
template <class V>
void visit(TableChunk& m, V& v) {
  v(m.offset);
  v(m.total_bytes);
  // data_bytes is not sent: the body length implies it.
  for (std::size_t i = 0; i < m.data_bytes && i < kMaxTableChunkBytes; ++i) v(m.data[i]);
}
template <class V>
void visit(TableCommit& m, V& v) {
  v(m.total_bytes);
  v(m.crc32);
}
template <class V>
void visit(Telemetry& m, V& v) {
  v(m.time_us);
  v(m.state);
  v(m.microsteps);
  for (FingerTelemetry& f : m.fingers) {
    v(f.adc_code);
    v(f.contact);
    v(f.node);
    v(f.position_mm);
    v(f.force_n);
    v(f.confidence);
    v(f.flags);
    v(f.object_compliance_mm_per_n);
    v(f.object_sigma_mm_per_n);
  }
}
template <class V>
void visit(Event& m, V& v) {
  v(m.kind);
  v(m.finger);
  v(m.code);
  v(m.time_us);
}
template <class V>
void visit(Ack& m, V& v) {
  v(m.acked_sequence);
}
template <class V>
void visit(Nack& m, V& v) {
  v(m.nacked_sequence);
  v(m.reason);
}
template <class V>
void visit(HilSensorSample& m, V& v) {
  v(m.time_us);
  for (std::uint16_t& code : m.adc_codes) v(code);
  v(m.switches);
}
template <class V>
void visit(HilStepPosition& m, V& v) {
  v(m.time_us);
  v(m.microsteps);
}
template <class V>
void visit(PlantTruth& m, V& v) {
  v(m.time_us);
  v(m.plant_microsteps);
  for (FingerTruth& f : m.fingers) {
    v(f.reference_force_n);
    v(f.true_force_n);
    v(f.true_position_mm);
    v(f.in_contact);
  }
}

// Const messages are walked read-only; visit() takes them mutable so one
// description serves both directions.
template <class Message, class V>
void visit_const(const Message& m, V& v) {
  visit(const_cast<Message&>(m), v);
}

using little_endian::BufferSink;
using little_endian::Reader;
using little_endian::SizeCounter;
using little_endian::to_bits;
using little_endian::Writer;

// NaN and ±inf have all exponent bits set; nothing downstream expects them.
bool finite(float value) {
  return (to_bits(value) & 0x7F800000u) != 0x7F800000u;
}

Status ok_if(bool condition) {
  return condition ? Status::kOk : Status::kBadValue;
}

Status check(const Hello& m) {
  // NUL-terminated, and zero after the NUL so a body round-trips byte-exactly.
  if (m.firmware_version[kFirmwareVersionBytes] != '\0') return Status::kBadValue;
  bool ended = false;
  for (char c : m.firmware_version) {
    if (ended && c != '\0') return Status::kBadValue;
    ended = ended || c == '\0';
  }
  return Status::kOk;
}
Status check(const StartGrasp& m) {
  return ok_if(to_bits(m.mode) <= to_bits(GraspMode::kForceControl) && finite(m.force_limit_n) &&
               finite(m.speed_mm_per_s));
}
Status check(const Stop&) {
  return Status::kOk;
}
Status check(const Open&) {
  return Status::kOk;
}
Status check(const ClearFault&) {
  return Status::kOk;
}
Status check(const GetParam&) {
  return Status::kOk;
}
Status check(const SetParam& m) {
  return ok_if(finite(m.value));
}
Status check(const ParamValue& m) {
  return ok_if(finite(m.value));
}
Status check(const TableChunk& m) {
  return ok_if(m.data_bytes >= 1 && m.data_bytes <= kMaxTableChunkBytes &&
               m.offset <= m.total_bytes && m.data_bytes <= m.total_bytes - m.offset);
}
Status check(const TableCommit& m) {
  return ok_if(m.total_bytes > 0);
}
Status check(const Telemetry& m) {
  if (to_bits(m.state) > to_bits(GripperState::kHoming)) return Status::kBadValue;
  for (const FingerTelemetry& f : m.fingers) {
    if (f.contact > 1 || !finite(f.position_mm) || !finite(f.force_n) || !finite(f.confidence) ||
        !finite(f.object_compliance_mm_per_n) || !finite(f.object_sigma_mm_per_n) ||
        f.object_sigma_mm_per_n < 0.0f)
      return Status::kBadValue;
  }
  return Status::kOk;
}
Status check(const Event& m) {
  return ok_if(to_bits(m.kind) <= to_bits(EventKind::kFault) &&
               (m.finger < kFingerCount || m.finger == kNoFinger));
}
Status check(const Ack&) {
  return Status::kOk;
}
Status check(const Nack& m) {
  return ok_if(to_bits(m.reason) <= to_bits(NackReason::kBusy));
}
Status check(const HilSensorSample& m) {
  return ok_if((m.switches & ~kSwitchOpenLimit) == 0);
}
Status check(const HilStepPosition&) {
  return Status::kOk;
}
Status check(const PlantTruth& m) {
  for (const FingerTruth& f : m.fingers) {
    if (f.in_contact > 1 || !finite(f.reference_force_n) || !finite(f.true_force_n) ||
        !finite(f.true_position_mm))
      return Status::kBadValue;
  }
  return Status::kOk;
}

template <class Message>
std::size_t size_of(const Message& m) {
  SizeCounter counter;
  visit_const(m, counter);
  return counter.bytes;
}

// The body length a decode expects; table_chunk's carries its data size.
template <class Message>
bool prepare_for_body(Message& staging, std::size_t size) {
  return size == size_of(staging);
}
bool prepare_for_body(TableChunk& staging, std::size_t size) {
  const std::size_t fixed = size_of(TableChunk{});
  if (size <= fixed || size > fixed + kMaxTableChunkBytes) return false;
  staging.data_bytes = static_cast<std::uint8_t>(size - fixed);
  return true;
}

}  // namespace

template <class Message>
Status check_message(const Message& message) {
  return check(message);
}

template <class Message>
std::size_t body_size(const Message& message) {
  return size_of(message);
}

template <class Message>
EncodeResult encode_body(const Message& message, std::uint8_t* out, std::size_t capacity) {
  const Status status = check(message);
  if (status != Status::kOk) return {status, 0};
  const std::size_t size = size_of(message);
  if (size > capacity) return {Status::kBufferTooSmall, 0};
  BufferSink sink{out};
  Writer<BufferSink> writer{sink};
  visit_const(message, writer);
  return {Status::kOk, size};
}

template <class Message>
Status decode_body(const std::uint8_t* body, std::size_t size, Message* out) {
  Message staging{};
  if (!prepare_for_body(staging, size)) return Status::kBadLength;
  Reader reader{body};
  visit(staging, reader);
  const Status status = check(staging);
  if (status == Status::kOk) *out = staging;
  return status;
}

template <class Message>
EncodeResult encode_message(const Message& message, std::uint16_t sequence, std::uint8_t* out,
                            std::size_t capacity) {
  const Status status = check(message);
  if (status != Status::kOk) return {status, 0};
  FrameWriter frame(out, capacity);
  frame.begin(Message::kType, sequence, static_cast<std::uint16_t>(size_of(message)));
  Writer<FrameWriter> writer{frame};  // straight into the frame: no body copy
  visit_const(message, writer);
  return frame.finish();
}

bool is_known_type(std::uint8_t type) {
  switch (static_cast<MessageType>(type)) {
    case MessageType::kHello:
    case MessageType::kStartGrasp:
    case MessageType::kStop:
    case MessageType::kOpen:
    case MessageType::kGetParam:
    case MessageType::kSetParam:
    case MessageType::kParamValue:
    case MessageType::kTableChunk:
    case MessageType::kTableCommit:
    case MessageType::kClearFault:
    case MessageType::kTelemetry:
    case MessageType::kEvent:
    case MessageType::kAck:
    case MessageType::kNack:
    case MessageType::kHilSensorSample:
    case MessageType::kHilStepPosition:
    case MessageType::kPlantTruth:
      return true;
  }
  return false;
}

bool body_length_ok(MessageType type, std::size_t body_length) {
  switch (type) {
    case MessageType::kHello:
      return body_length == size_of(Hello{});
    case MessageType::kStartGrasp:
      return body_length == size_of(StartGrasp{});
    case MessageType::kStop:
      return body_length == size_of(Stop{});
    case MessageType::kOpen:
      return body_length == size_of(Open{});
    case MessageType::kGetParam:
      return body_length == size_of(GetParam{});
    case MessageType::kSetParam:
      return body_length == size_of(SetParam{});
    case MessageType::kParamValue:
      return body_length == size_of(ParamValue{});
    case MessageType::kTableChunk: {
      TableChunk staging;
      return prepare_for_body(staging, body_length);
    }
    case MessageType::kTableCommit:
      return body_length == size_of(TableCommit{});
    case MessageType::kClearFault:
      return body_length == size_of(ClearFault{});
    case MessageType::kTelemetry:
      return body_length == size_of(Telemetry{});
    case MessageType::kEvent:
      return body_length == size_of(Event{});
    case MessageType::kAck:
      return body_length == size_of(Ack{});
    case MessageType::kNack:
      return body_length == size_of(Nack{});
    case MessageType::kHilSensorSample:
      return body_length == size_of(HilSensorSample{});
    case MessageType::kHilStepPosition:
      return body_length == size_of(HilStepPosition{});
    case MessageType::kPlantTruth:
      return body_length == size_of(PlantTruth{});
  }
  return false;
}

#define ROPEGRIP_PROTOCOL_MESSAGE(M)                                       \
  template Status check_message(const M&);                                 \
  template std::size_t body_size(const M&);                                \
  template EncodeResult encode_body(const M&, std::uint8_t*, std::size_t); \
  template Status decode_body(const std::uint8_t*, std::size_t, M*);       \
  template EncodeResult encode_message(const M&, std::uint16_t, std::uint8_t*, std::size_t);

ROPEGRIP_PROTOCOL_MESSAGE(Hello)
ROPEGRIP_PROTOCOL_MESSAGE(StartGrasp)
ROPEGRIP_PROTOCOL_MESSAGE(Stop)
ROPEGRIP_PROTOCOL_MESSAGE(Open)
ROPEGRIP_PROTOCOL_MESSAGE(GetParam)
ROPEGRIP_PROTOCOL_MESSAGE(SetParam)
ROPEGRIP_PROTOCOL_MESSAGE(ParamValue)
ROPEGRIP_PROTOCOL_MESSAGE(TableChunk)
ROPEGRIP_PROTOCOL_MESSAGE(TableCommit)
ROPEGRIP_PROTOCOL_MESSAGE(ClearFault)
ROPEGRIP_PROTOCOL_MESSAGE(Telemetry)
ROPEGRIP_PROTOCOL_MESSAGE(Event)
ROPEGRIP_PROTOCOL_MESSAGE(Ack)
ROPEGRIP_PROTOCOL_MESSAGE(Nack)
ROPEGRIP_PROTOCOL_MESSAGE(HilSensorSample)
ROPEGRIP_PROTOCOL_MESSAGE(HilStepPosition)
ROPEGRIP_PROTOCOL_MESSAGE(PlantTruth)
#undef ROPEGRIP_PROTOCOL_MESSAGE

}  // namespace ropegrip::protocol
