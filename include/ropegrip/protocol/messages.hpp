// The messages of the serial link (docs/protocol.md §4): plain structs with
// explicit little-endian bodies. Decoding checks the body length exactly and
// every enum and float, so a frame from the wire can never put an invalid
// value into the firmware.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "ropegrip/protocol/framing.hpp"

namespace ropegrip::protocol {

inline constexpr int kFingerCount = 3;
inline constexpr std::size_t kFirmwareVersionBytes = 16;
inline constexpr std::size_t kMaxTableChunkBytes = 200;

// Capability bits of hello; unknown bits are carried, not refused.
inline constexpr std::uint32_t kCapabilityTableUpload = 1u << 0;
inline constexpr std::uint32_t kCapabilityPaperMethod = 1u << 1;
inline constexpr std::uint32_t kCapabilityModelMethod = 1u << 2;
inline constexpr std::uint32_t kCapabilityHil = 1u << 3;  // speaks the hil_* pair

// Per-finger telemetry flags.
inline constexpr std::uint8_t kFingerFlagSensorFault = 1u << 0;  // code out of range or stuck
inline constexpr std::uint8_t kFingerFlagPaperMethod = 1u << 1;  // estimate from the paper's method
inline constexpr std::uint8_t kFingerFlagComplete = 1u << 2;     // grasp completion seen
inline constexpr std::uint8_t kFingerFlagObject = 1u << 3;       // object compliance estimated

// Both directions, first frame after the link opens: the peer's protocol
// version, firmware build and what it supports.
struct Hello {
  static constexpr MessageType kType = MessageType::kHello;
  std::uint8_t protocol_version = kProtocolVersion;
  std::array<char, kFirmwareVersionBytes + 1> firmware_version = {};  // NUL-terminated
  std::uint32_t capabilities = 0;
};

enum class GraspMode : std::uint8_t {
  kToStepTarget = 0,  // close to target_microsteps, then hold
  kToForceLimit = 1,  // close until the mean force of the fingers in contact reaches the limit
  kForceControl = 2,  // close to the target force and hold it there (backing off as needed)
};

struct StartGrasp {
  static constexpr MessageType kType = MessageType::kStartGrasp;
  GraspMode mode = GraspMode::kToForceLimit;
  std::int32_t target_microsteps = 0;
  float force_limit_n = 0.0f;
  float speed_mm_per_s = 0.0f;  // sleeve speed
};

struct Stop {
  static constexpr MessageType kType = MessageType::kStop;
};

struct Open {
  static constexpr MessageType kType = MessageType::kOpen;
};

// Leave the fault state (idle) if the cause is gone; else nack wrong state.
struct ClearFault {
  static constexpr MessageType kType = MessageType::kClearFault;
};

// Parameter ids belong to the firmware core; the protocol only carries them.
struct GetParam {
  static constexpr MessageType kType = MessageType::kGetParam;
  std::uint16_t param_id = 0;
};

struct SetParam {
  static constexpr MessageType kType = MessageType::kSetParam;
  std::uint16_t param_id = 0;
  float value = 0.0f;
};

// The answer to get_param (and to set_param: the value now in force).
struct ParamValue {
  static constexpr MessageType kType = MessageType::kParamValue;
  std::uint16_t param_id = 0;
  float value = 0.0f;
};

// A piece of a sensing-table blob (docs/sensing.md); applied only after a
// table_commit whose size and CRC match the assembled blob.
struct TableChunk {
  static constexpr MessageType kType = MessageType::kTableChunk;
  std::uint32_t offset = 0;       // of data[0] in the blob
  std::uint32_t total_bytes = 0;  // the whole blob
  std::uint8_t data_bytes = 0;    // 1 … kMaxTableChunkBytes, implied by the body length
  std::array<std::uint8_t, kMaxTableChunkBytes> data = {};
};

struct TableCommit {
  static constexpr MessageType kType = MessageType::kTableCommit;
  std::uint32_t total_bytes = 0;
  std::uint32_t crc32 = 0;  // CRC-32 (IEEE) of the whole blob
};

// Wire values of the firmware state machine (DESIGN.md §4).
enum class GripperState : std::uint8_t {
  kIdle = 0,
  kClosing = 1,
  kContact = 2,
  kHolding = 3,
  kOpening = 4,
  kFault = 5,
  kHoming = 6,  // driving open to the limit switch to find position 0
};

struct FingerTelemetry {
  std::uint16_t adc_code = 0;  // angle sensor, raw
  std::uint8_t contact = 0;    // 0 or 1
  std::int16_t node = 0;       // contact node (DESIGN.md §2.1 numbering), 0 = none
  float position_mm = 0.0f;    // contact arc length from the tip
  float force_n = 0.0f;
  float confidence = 0.0f;  // 0 … 1
  std::uint8_t flags = 0;   // kFingerFlag*
  // The object's give per newton under this finger and its standard error
  // (docs/sensing.md §7); valid with kFingerFlagObject, else 0.
  float object_compliance_mm_per_n = 0.0f;
  float object_sigma_mm_per_n = 0.0f;
};

struct Telemetry {
  static constexpr MessageType kType = MessageType::kTelemetry;
  std::uint32_t time_us = 0;  // device clock, wraps after 71 min
  GripperState state = GripperState::kIdle;
  std::int32_t microsteps = 0;  // drive position
  std::array<FingerTelemetry, kFingerCount> fingers = {};
};

enum class EventKind : std::uint8_t {
  kContact = 0,
  kLimit = 1,
  kFault = 2,
};

inline constexpr std::uint8_t kNoFinger = 0xFF;  // event not tied to a finger

struct Event {
  static constexpr MessageType kType = MessageType::kEvent;
  EventKind kind = EventKind::kContact;
  std::uint8_t finger = kNoFinger;  // 0 … kFingerCount − 1, or kNoFinger
  std::uint16_t code = 0;           // limit or fault code (firmware core)
  std::uint32_t time_us = 0;
};

struct Ack {
  static constexpr MessageType kType = MessageType::kAck;
  std::uint16_t acked_sequence = 0;
};

enum class NackReason : std::uint8_t {
  kUnsupported = 0,  // known type this peer does not handle
  kBadValue = 1,     // decode_message refused a field
  kWrongState = 2,   // not allowed in the current state
  kUnknownParam = 3,
  kTableOutOfOrder = 4,  // chunk offset/total inconsistent with the upload so far
  kTableInvalid = 5,     // commit: size or CRC mismatch, or the tables failed their checks
  kBusy = 6,
};

struct Nack {
  static constexpr MessageType kType = MessageType::kNack;
  std::uint16_t nacked_sequence = 0;
  NackReason reason = NackReason::kUnsupported;
};

// Hardware-in-the-loop pair of the QEMU run: the plant on the host sends
// sensor samples in, the firmware sends its step position out.
inline constexpr std::uint8_t kSwitchOpenLimit = 1u << 0;  // open-limit switch closed

struct HilSensorSample {
  static constexpr MessageType kType = MessageType::kHilSensorSample;
  std::uint32_t time_us = 0;
  std::array<std::uint16_t, kFingerCount> adc_codes = {};
  std::uint8_t switches = 0;  // kSwitch* bits; others must be 0
};

struct HilStepPosition {
  static constexpr MessageType kType = MessageType::kHilStepPosition;
  std::uint32_t time_us = 0;
  std::int32_t microsteps = 0;
};

// Sent only by a virtual gripper (the SIL) after each telemetry frame: what
// the twin's reference sensor measured and the hidden truth, for the
// studio's "actual force" and for scoring. The firmware never reads it.
struct FingerTruth {
  float reference_force_n = 0.0f;  // the object's force sensor (noisy)
  float true_force_n = 0.0f;
  float true_position_mm = 0.0f;  // contact arc length from the tip, 0 = none
  std::uint8_t in_contact = 0;    // 0 or 1
};

struct PlantTruth {
  static constexpr MessageType kType = MessageType::kPlantTruth;
  std::uint32_t time_us = 0;          // the telemetry frame's time
  std::int32_t plant_microsteps = 0;  // the twin's drive position, 0 = at the open-limit switch
  std::array<FingerTruth, kFingerCount> fingers = {};
};

// Defined for the message structs above (explicitly instantiated).
template <class Message>
Status check_message(const Message& message);  // kOk or kBadValue
template <class Message>
std::size_t body_size(const Message& message);
template <class Message>
EncodeResult encode_body(const Message& message, std::uint8_t* out, std::size_t capacity);
// On any error *out is left as it was.
template <class Message>
Status decode_body(const std::uint8_t* body, std::size_t size, Message* out);
// A whole frame (encode_frame) into out.
template <class Message>
EncodeResult encode_message(const Message& message, std::uint16_t sequence, std::uint8_t* out,
                            std::size_t capacity);

template <class Message>
Status decode_message(const Frame& frame, Message* out) {
  if (frame.header.type != Message::kType) return Status::kWrongType;
  return decode_body(frame.body, frame.header.body_length, out);
}

}  // namespace ropegrip::protocol
