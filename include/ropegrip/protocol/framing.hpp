// Serial-link framing shared by the firmware, the SIL, the QEMU harness and
// the studio (docs/protocol.md §1–3): payload = header + body + CRC-32,
// COBS-encoded between 0x00 delimiters. After pw_hdlc: a decoder fed one byte
// at a time that returns a status, caller-owned buffers, no heap, no
// exceptions, the same code on the MCU and the host.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ropegrip::protocol {

inline constexpr std::uint8_t kProtocolVersion = 1;
inline constexpr std::size_t kHeaderBytes = 6;  // version u8, type u8, sequence u16, length u16
inline constexpr std::size_t kCrcBytes = 4;
inline constexpr std::size_t kMaxBodyBytes = 256;
inline constexpr std::size_t kMaxPayloadBytes = kHeaderBytes + kMaxBodyBytes + kCrcBytes;
// COBS adds one code byte per started run of 254 bytes; plus two delimiters.
inline constexpr std::size_t cobs_max_encoded_bytes(std::size_t raw_bytes) {
  return raw_bytes + raw_bytes / 254 + 1;
}
inline constexpr std::size_t kMaxFrameBytes = cobs_max_encoded_bytes(kMaxPayloadBytes) + 2;

enum class MessageType : std::uint8_t {
  kHello = 0x01,
  kStartGrasp = 0x02,
  kStop = 0x03,
  kOpen = 0x04,
  kGetParam = 0x05,
  kSetParam = 0x06,
  kParamValue = 0x07,
  kTableChunk = 0x08,
  kTableCommit = 0x09,
  kClearFault = 0x0A,
  kTelemetry = 0x10,
  kEvent = 0x11,
  kAck = 0x12,
  kNack = 0x13,
  kHilSensorSample = 0x20,
  kHilStepPosition = 0x21,
  kPlantTruth = 0x30,
};

enum class Status : std::uint8_t {
  kOk = 0,
  kNeedMore,        // decoder: byte taken, no frame ended yet
  kFrame,           // decoder: a valid frame is ready (FrameDecoder::frame())
  kBadCrc,          // CRC-32 over header + body does not match
  kBadCobs,         // a delimiter came inside a COBS block (the code byte promised more)
  kTooLong,         // more than the buffer (kMaxPayloadBytes) before a delimiter
  kTruncated,       // shorter than header + CRC, or than the header's body length
  kBadVersion,      // CRC fine, another protocol version
  kUnknownType,     // CRC fine, a message type this version does not define
  kBadLength,       // body length: not the payload's, over kMaxBodyBytes, or not the type's
  kBadValue,        // message: a field out of range (enum value, non-finite float, ...)
  kWrongType,       // decode_message: the frame holds another message type
  kBufferTooSmall,  // encode: the output buffer cannot hold the frame
};

const char* to_string(Status status);

struct FrameHeader {
  std::uint8_t version = kProtocolVersion;
  MessageType type = MessageType::kHello;
  std::uint16_t sequence = 0;
  std::uint16_t body_length = 0;
};

// A decoded frame; body points into the decoder's buffer.
struct Frame {
  FrameHeader header;
  const std::uint8_t* body = nullptr;
};

struct EncodeResult {
  Status status = Status::kOk;
  std::size_t size = 0;  // bytes written when status is kOk
};

bool is_known_type(std::uint8_t type);
// Whether `body_length` is a legal body for `type` (exact, or a range for table_chunk).
bool body_length_ok(MessageType type, std::size_t body_length);

// COBS without delimiters: `size` raw bytes → no 0x00 in out.
EncodeResult cobs_encode(const std::uint8_t* raw, std::size_t size, std::uint8_t* out,
                         std::size_t capacity);

// One whole frame: 0x00, COBS(header + body + CRC-32), 0x00. The leading
// delimiter ends any garbage the receiver has buffered, so the frame survives it.
EncodeResult encode_frame(MessageType type, std::uint16_t sequence, const std::uint8_t* body,
                          std::size_t body_length, std::uint8_t* out, std::size_t capacity);

// Streams one frame into a caller buffer: COBS code bytes are patched in
// place and the CRC runs along, so no payload copy is needed.
class FrameWriter {
 public:
  FrameWriter(std::uint8_t* out, std::size_t capacity);
  void begin(MessageType type, std::uint16_t sequence, std::uint16_t body_length);
  void put(std::uint8_t byte);
  EncodeResult finish();  // appends the CRC and the closing delimiter

 private:
  void emit_raw(std::uint8_t byte);
  void put_cobs(std::uint8_t byte);
  void close_block();

  std::uint8_t* out_;
  std::size_t capacity_;
  std::size_t size_ = 0;
  std::size_t code_index_ = 0;  // where the current block's code byte goes
  std::uint8_t code_ = 1;       // current block length + 1
  std::uint32_t crc_ = 0;
  bool overflow_ = false;
};

struct DecoderCounters {
  std::uint32_t frames = 0;  // good frames returned as kFrame
  std::uint32_t bad_crc = 0;
  std::uint32_t bad_cobs = 0;
  std::uint32_t too_long = 0;
  std::uint32_t truncated = 0;
  std::uint32_t bad_version = 0;
  std::uint32_t unknown_type = 0;
  std::uint32_t bad_length = 0;
  // From the sequence numbers of CRC-valid frames: a number n ahead of the
  // expected one (1 ≤ n < 32768) is one gap and n dropped frames; a number
  // behind it (the peer restarted, or a duplicate) is a restart, a new baseline.
  std::uint32_t sequence_gaps = 0;
  std::uint32_t dropped_frames = 0;
  std::uint32_t sequence_restarts = 0;
  // Bytes of a partial frame ended by the first delimiter after
  // construction or reset_frame(): the tail of a frame sent before this
  // side listened (a whole frame there decodes as usual). Not an error.
  std::uint32_t bytes_before_sync = 0;

  std::uint32_t errors() const {
    return bad_crc + bad_cobs + too_long + truncated + bad_version + unknown_type + bad_length;
  }
};

class FrameDecoder {
 public:
  // `buffer` holds one decoded payload; kMaxPayloadBytes takes every legal frame.
  FrameDecoder(std::uint8_t* buffer, std::size_t capacity);

  // Feed one received byte. Errors are reported once, at the delimiter that
  // ends the bad frame (kTooLong as soon as it overflows, then the rest is
  // skipped); the decoder is then at the next frame's start.
  Status push(std::uint8_t byte);

  // Valid after push() returned kFrame, until the next push().
  const Frame& frame() const { return frame_; }
  const DecoderCounters& counters() const { return counters_; }
  void reset_counters() { counters_ = {}; }
  // The peer (re)started its numbering at the frame just decoded (e.g. a
  // hello): the next frame should carry `sequence` + 1, and a gap after it
  // counts as one.
  void restart_sequence(std::uint16_t sequence) {
    have_sequence_ = true;
    next_sequence_ = static_cast<std::uint16_t>(sequence + 1);
  }
  // Drop a partial frame and wait for the next delimiter, as after
  // construction (e.g. after the link was reopened).
  void reset_frame();

 private:
  Status end_of_frame();
  void clear_frame();
  Status refuse(Status status);  // fail(), or a tail before the first delimiter
  Status fail(Status status);
  void track_sequence(std::uint16_t sequence);

  std::uint8_t* buffer_;
  std::size_t capacity_;
  std::size_t size_ = 0;           // decoded payload bytes so far
  std::size_t encoded_bytes_ = 0;  // COBS bytes since the last delimiter
  std::uint8_t block_left_ = 0;    // data bytes still due in the current COBS block
  bool zero_pending_ = false;      // the block just ended stands for a 0x00 (unless last)
  bool discarding_ = false;        // after kTooLong: skip to the next delimiter
  bool synced_ = false;            // a delimiter seen since construction / reset_frame()
  bool have_sequence_ = false;
  std::uint16_t next_sequence_ = 0;
  Frame frame_;
  DecoderCounters counters_;
};

}  // namespace ropegrip::protocol
