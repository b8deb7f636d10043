#include "ropegrip/protocol/framing.hpp"

#include "ropegrip/common/little_endian.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"  // crc32: one CRC-32 for tables and frames

namespace ropegrip::protocol {
namespace {

constexpr std::uint8_t kDelimiter = 0x00;
constexpr std::uint8_t kMaxCode = 0xFF;  // a block of 254 data bytes, no implied zero

using little_endian::get_u16;
using little_endian::get_u32;

}  // namespace

const char* to_string(Status status) {
  switch (status) {
    case Status::kOk:
      return "ok";
    case Status::kNeedMore:
      return "need more bytes";
    case Status::kFrame:
      return "frame";
    case Status::kBadCrc:
      return "CRC-32 mismatch";
    case Status::kBadCobs:
      return "delimiter inside a COBS block";
    case Status::kTooLong:
      return "frame longer than the buffer";
    case Status::kTruncated:
      return "frame shorter than its header and CRC";
    case Status::kBadVersion:
      return "unsupported protocol version";
    case Status::kUnknownType:
      return "unknown message type";
    case Status::kBadLength:
      return "body length does not match";
    case Status::kBadValue:
      return "field out of range";
    case Status::kWrongType:
      return "frame holds another message type";
    case Status::kBufferTooSmall:
      return "output buffer too small";
  }
  return "unknown status";
}

EncodeResult cobs_encode(const std::uint8_t* raw, std::size_t size, std::uint8_t* out,
                         std::size_t capacity) {
  std::size_t n = 0;
  std::size_t code_index = n++;
  std::uint8_t code = 1;
  bool overflow = false;
  auto emit = [&](std::size_t index, std::uint8_t byte) {
    if (index < capacity) {
      out[index] = byte;
    } else {
      overflow = true;
    }
  };
  for (std::size_t i = 0; i < size; ++i) {
    // A full block is closed only when more bytes follow (canonical COBS).
    const int closes = (code == kMaxCode) + (raw[i] == 0);  // a full block, then a zero's
    for (int c = 0; c < closes; ++c) {
      emit(code_index, code);
      code_index = n++;
      code = 1;
    }
    if (raw[i] != 0) {
      emit(n++, raw[i]);
      ++code;
    }
  }
  emit(code_index, code);
  if (overflow) return {Status::kBufferTooSmall, 0};
  return {Status::kOk, n};
}

FrameWriter::FrameWriter(std::uint8_t* out, std::size_t capacity)
    : out_(out), capacity_(capacity) {}

void FrameWriter::emit_raw(std::uint8_t byte) {
  if (size_ < capacity_) {
    out_[size_] = byte;
  } else {
    overflow_ = true;
  }
  ++size_;
}

void FrameWriter::close_block() {
  if (code_index_ < capacity_) out_[code_index_] = code_;
  code_index_ = size_;
  emit_raw(kDelimiter);  // reserves the next block's code byte, set when the block closes
  code_ = 1;
}

void FrameWriter::put_cobs(std::uint8_t byte) {
  // As cobs_encode: a full block is closed only when another byte follows.
  if (code_ == kMaxCode) close_block();
  if (byte == 0) {
    close_block();
  } else {
    emit_raw(byte);
    ++code_;
  }
}

void FrameWriter::begin(MessageType type, std::uint16_t sequence, std::uint16_t body_length) {
  size_ = 0;
  overflow_ = false;
  crc_ = 0;
  emit_raw(kDelimiter);
  code_index_ = size_;
  emit_raw(kDelimiter);
  code_ = 1;
  put(kProtocolVersion);
  put(static_cast<std::uint8_t>(type));
  put(static_cast<std::uint8_t>(sequence));
  put(static_cast<std::uint8_t>(sequence >> 8));
  put(static_cast<std::uint8_t>(body_length));
  put(static_cast<std::uint8_t>(body_length >> 8));
}

void FrameWriter::put(std::uint8_t byte) {
  // Byte-wise CRC: frames are short and the bitwise crc32 keeps flash small.
  crc_ = sensing::crc32(&byte, 1, crc_);
  put_cobs(byte);
}

EncodeResult FrameWriter::finish() {
  const std::uint32_t crc = crc_;
  for (int b = 0; b < 4; ++b) put_cobs(static_cast<std::uint8_t>(crc >> (8 * b)));
  if (code_index_ < capacity_) out_[code_index_] = code_;
  emit_raw(kDelimiter);
  if (overflow_) return {Status::kBufferTooSmall, 0};
  return {Status::kOk, size_};
}

EncodeResult encode_frame(MessageType type, std::uint16_t sequence, const std::uint8_t* body,
                          std::size_t body_length, std::uint8_t* out, std::size_t capacity) {
  if (body_length > kMaxBodyBytes) return {Status::kTooLong, 0};
  if (body_length > 0 && body == nullptr) return {Status::kBadValue, 0};
  FrameWriter writer(out, capacity);
  writer.begin(type, sequence, static_cast<std::uint16_t>(body_length));
  for (std::size_t i = 0; i < body_length; ++i) writer.put(body[i]);
  return writer.finish();
}

FrameDecoder::FrameDecoder(std::uint8_t* buffer, std::size_t capacity)
    : buffer_(buffer), capacity_(capacity) {}

void FrameDecoder::reset_frame() {
  clear_frame();
  synced_ = false;
}

void FrameDecoder::clear_frame() {
  size_ = 0;
  encoded_bytes_ = 0;
  block_left_ = 0;
  zero_pending_ = false;
  discarding_ = false;
}

Status FrameDecoder::fail(Status status) {
  switch (status) {
    case Status::kBadCrc:
      ++counters_.bad_crc;
      break;
    case Status::kBadCobs:
      ++counters_.bad_cobs;
      break;
    case Status::kTooLong:
      ++counters_.too_long;
      break;
    case Status::kTruncated:
      ++counters_.truncated;
      break;
    case Status::kBadVersion:
      ++counters_.bad_version;
      break;
    case Status::kUnknownType:
      ++counters_.unknown_type;
      break;
    default:
      ++counters_.bad_length;
      break;
  }
  return status;
}

Status FrameDecoder::refuse(Status status) {
  if (synced_) return fail(status);
  // Joined mid-stream (docs/protocol.md §1): the first bytes after
  // construction or reset_frame() may be the tail of a frame sent before we
  // listened. A tail is not an error; a whole frame there still decodes.
  counters_.bytes_before_sync += static_cast<std::uint32_t>(encoded_bytes_);
  return Status::kNeedMore;
}

Status FrameDecoder::push(std::uint8_t byte) {
  if (byte == kDelimiter) {
    const Status status = end_of_frame();
    const bool discarded = discarding_;
    const Status result = discarded || status == Status::kFrame || status == Status::kNeedMore
                              ? status
                              : refuse(status);
    clear_frame();
    synced_ = true;
    // A frame too long was reported when it overflowed: its end is silent.
    return discarded ? Status::kNeedMore : result;
  }
  if (discarding_) {
    if (!synced_) ++counters_.bytes_before_sync;
    return Status::kNeedMore;
  }
  ++encoded_bytes_;
  if (block_left_ == 0) {  // a code byte: the previous block's implied zero, if any, is real
    if (zero_pending_) {
      if (size_ == capacity_) {
        discarding_ = true;
        return refuse(Status::kTooLong);
      }
      buffer_[size_++] = 0;
    }
    block_left_ = static_cast<std::uint8_t>(byte - 1);
    zero_pending_ = byte != kMaxCode;
    return Status::kNeedMore;
  }
  if (size_ == capacity_) {
    discarding_ = true;
    return refuse(Status::kTooLong);
  }
  buffer_[size_++] = byte;
  --block_left_;
  return Status::kNeedMore;
}

Status FrameDecoder::end_of_frame() {
  if (discarding_ || encoded_bytes_ == 0) return Status::kNeedMore;  // empty: 0x00 0x00
  if (block_left_ != 0) return Status::kBadCobs;
  if (size_ < kHeaderBytes + kCrcBytes) return Status::kTruncated;
  const std::uint16_t body_length = get_u16(buffer_ + 4);
  if (body_length > kMaxBodyBytes) return Status::kBadLength;
  // Length before CRC: a frame cut short has no CRC where the header says.
  const std::size_t expected = kHeaderBytes + body_length + kCrcBytes;
  if (size_ < expected) return Status::kTruncated;
  if (size_ > expected) return Status::kBadLength;
  if (sensing::crc32(buffer_, size_ - kCrcBytes) != get_u32(buffer_ + size_ - kCrcBytes))
    return Status::kBadCrc;
  if (buffer_[0] != kProtocolVersion) return Status::kBadVersion;
  const std::uint16_t sequence = get_u16(buffer_ + 2);
  track_sequence(sequence);  // every intact frame of this version used a sequence number
  if (!is_known_type(buffer_[1])) return Status::kUnknownType;
  const auto type = static_cast<MessageType>(buffer_[1]);
  if (!body_length_ok(type, body_length)) return Status::kBadLength;
  frame_.header = {buffer_[0], type, sequence, body_length};
  frame_.body = buffer_ + kHeaderBytes;
  ++counters_.frames;
  return Status::kFrame;
}

void FrameDecoder::track_sequence(std::uint16_t sequence) {
  if (have_sequence_) {
    const auto ahead = static_cast<std::uint16_t>(sequence - next_sequence_);
    if (ahead != 0 && ahead < 0x8000u) {
      ++counters_.sequence_gaps;
      counters_.dropped_frames += ahead;
    } else if (ahead != 0) {
      ++counters_.sequence_restarts;
    }
  }
  have_sequence_ = true;
  next_sequence_ = static_cast<std::uint16_t>(sequence + 1);
}

}  // namespace ropegrip::protocol
