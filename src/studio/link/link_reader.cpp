#include "ropegrip/studio/link/link_reader.hpp"

#include <QtCore/QElapsedTimer>
#include <QtCore/QIODevice>

namespace ropegrip::studio::link {
namespace p = ropegrip::protocol;

QString describe_status(p::Status status) {
  switch (status) {
    case p::Status::kOk:
      return QStringLiteral("ok");
    case p::Status::kNeedMore:
      return QStringLiteral("incomplete");
    case p::Status::kFrame:
      return QStringLiteral("frame");
    case p::Status::kBadCrc:
      return QStringLiteral("bad CRC");
    case p::Status::kBadCobs:
      return QStringLiteral("bad COBS (frame cut mid-block)");
    case p::Status::kTooLong:
      return QStringLiteral("frame too long");
    case p::Status::kTruncated:
      return QStringLiteral("truncated frame");
    case p::Status::kBadVersion:
      return QStringLiteral("another protocol version");
    case p::Status::kUnknownType:
      return QStringLiteral("unknown message type");
    case p::Status::kBadLength:
      return QStringLiteral("bad body length");
    case p::Status::kBadValue:
      return QStringLiteral("bad value");
    case p::Status::kWrongType:
      return QStringLiteral("wrong message type");
    case p::Status::kBufferTooSmall:
      return QStringLiteral("buffer too small");
  }
  return QStringLiteral("status %1").arg(static_cast<int>(status));
}

QString describe_nack_reason(p::NackReason reason) {
  switch (reason) {
    case p::NackReason::kUnsupported:
      return QStringLiteral("unsupported by this device");
    case p::NackReason::kBadValue:
      return QStringLiteral("bad value");
    case p::NackReason::kWrongState:
      return QStringLiteral("not allowed in the current state");
    case p::NackReason::kUnknownParam:
      return QStringLiteral("unknown parameter");
    case p::NackReason::kTableOutOfOrder:
      return QStringLiteral("table chunk out of order");
    case p::NackReason::kTableInvalid:
      return QStringLiteral("table invalid (size, CRC or checks)");
    case p::NackReason::kBusy:
      return QStringLiteral("busy");
  }
  return QStringLiteral("reason %1").arg(static_cast<int>(reason));
}

QString describe_state(p::GripperState state) {
  switch (state) {
    case p::GripperState::kIdle:
      return QStringLiteral("idle");
    case p::GripperState::kClosing:
      return QStringLiteral("closing");
    case p::GripperState::kContact:
      return QStringLiteral("contact");
    case p::GripperState::kHolding:
      return QStringLiteral("holding");
    case p::GripperState::kOpening:
      return QStringLiteral("opening");
    case p::GripperState::kFault:
      return QStringLiteral("fault");
    case p::GripperState::kHoming:
      return QStringLiteral("homing");
  }
  return QStringLiteral("state %1").arg(static_cast<int>(state));
}

namespace {

QString type_name(p::MessageType type) {
  switch (type) {
    case p::MessageType::kHello:
      return QStringLiteral("hello");
    case p::MessageType::kStartGrasp:
      return QStringLiteral("start_grasp");
    case p::MessageType::kStop:
      return QStringLiteral("stop");
    case p::MessageType::kOpen:
      return QStringLiteral("open");
    case p::MessageType::kGetParam:
      return QStringLiteral("get_param");
    case p::MessageType::kSetParam:
      return QStringLiteral("set_param");
    case p::MessageType::kParamValue:
      return QStringLiteral("param_value");
    case p::MessageType::kTableChunk:
      return QStringLiteral("table_chunk");
    case p::MessageType::kTableCommit:
      return QStringLiteral("table_commit");
    case p::MessageType::kClearFault:
      return QStringLiteral("clear_fault");
    case p::MessageType::kTelemetry:
      return QStringLiteral("telemetry");
    case p::MessageType::kEvent:
      return QStringLiteral("event");
    case p::MessageType::kAck:
      return QStringLiteral("ack");
    case p::MessageType::kNack:
      return QStringLiteral("nack");
    case p::MessageType::kHilSensorSample:
      return QStringLiteral("hil_sensor_sample");
    case p::MessageType::kHilStepPosition:
      return QStringLiteral("hil_step_position");
    case p::MessageType::kPlantTruth:
      return QStringLiteral("plant_truth");
  }
  return QStringLiteral("type 0x%1").arg(static_cast<int>(type), 2, 16, QLatin1Char('0'));
}

}  // namespace

LinkReader::LinkReader(QObject* parent) : QObject(parent) {
  read_more_.setSingleShot(true);
  read_more_.setInterval(0);
  connect(&read_more_, &QTimer::timeout, this, [this] { read_available(); });
}

void LinkReader::attach(QIODevice* device) {
  if (device_) disconnect(device_, nullptr, this, nullptr);
  read_more_.stop();
  device_ = device;
  decoder_.reset_frame();
  closed_reported_ = false;
  if (!device) return;
  connect(device, &QIODevice::readyRead, this, [this] { read_available(); });
  connect(device, &QIODevice::readChannelFinished, this, [this] {
    read_available(Drain::kAll);  // what came before the end
    if (!closed_reported_) {
      closed_reported_ = true;
      emit deviceClosed(QStringLiteral("the device ended the link (end of data)"));
    }
  });
  connect(device, &QIODevice::aboutToClose, this, [this] {
    if (!closed_reported_) {
      closed_reported_ = true;
      emit deviceClosed(QStringLiteral("the device was closed"));
    }
  });
  // Bytes that arrived before attach() announce no readyRead of their own.
  read_available();
}

void LinkReader::read_available(Drain drain) {
  QIODevice* device = device_;
  if (!device || !device->isOpen()) return;
  QElapsedTimer spent;
  spent.start();
  char chunk[4096];
  while (device_ == device && device->bytesAvailable() > 0) {
    const qint64 n = device->read(chunk, sizeof chunk);
    if (n <= 0) break;
    feed(chunk, n);
    if (drain == Drain::kWithinBudget && spent.elapsed() >= read_budget_ms_) {
      // A threaded port keeps filling while we decode: without this cut the
      // loop need never end, and no timer of this thread would fire.
      if (device_ == device && device->bytesAvailable() > 0) read_more_.start();
      return;
    }
  }
}

void LinkReader::reset_counters() {
  decoder_.reset_counters();
  counters_ = {};
}

template <class Message>
bool LinkReader::decode(const p::Frame& frame, Message* out) {
  const p::Status status = p::decode_message(frame, out);
  if (status == p::Status::kOk) return true;
  ++counters_.bad_messages;
  emit frameRefused(status, QStringLiteral("%1 (seq %2): %3")
                                .arg(type_name(frame.header.type))
                                .arg(frame.header.sequence)
                                .arg(describe_status(status)));
  return false;
}

void LinkReader::feed(const char* data, qint64 size) {
  counters_.bytes += static_cast<std::uint64_t>(size);
  for (qint64 i = 0; i < size; ++i) {
    const p::Status status = decoder_.push(static_cast<std::uint8_t>(data[i]));
    if (status == p::Status::kNeedMore) continue;
    counters_.decoder = decoder_.counters();
    if (status == p::Status::kFrame) {
      handle_frame(decoder_.frame());
      continue;
    }
    if (status == p::Status::kBadVersion) {
      // The CRC held, so the payload's first byte (still in our buffer) is
      // the version the peer speaks.
      emit versionMismatch(buffer_[0]);
    }
    emit frameRefused(status, QStringLiteral("frame refused: %1").arg(describe_status(status)));
  }
  counters_.decoder = decoder_.counters();
}

void LinkReader::handle_frame(const p::Frame& frame) {
  const quint16 seq = frame.header.sequence;
  switch (frame.header.type) {
    case p::MessageType::kHello: {
      p::Hello m;
      if (decode(frame, &m)) emit helloReceived(m);
      return;
    }
    case p::MessageType::kTelemetry: {
      p::Telemetry m;
      if (decode(frame, &m)) {
        ++counters_.telemetry_frames;
        emit telemetryReceived(m, seq);
      }
      return;
    }
    case p::MessageType::kPlantTruth: {
      p::PlantTruth m;
      if (decode(frame, &m)) emit plantTruthReceived(m, seq);
      return;
    }
    case p::MessageType::kEvent: {
      p::Event m;
      if (decode(frame, &m)) emit eventReceived(m, seq);
      return;
    }
    case p::MessageType::kAck: {
      p::Ack m;
      if (decode(frame, &m)) emit ackReceived(m.acked_sequence);
      return;
    }
    case p::MessageType::kNack: {
      p::Nack m;
      if (decode(frame, &m)) emit nackReceived(m.nacked_sequence, m.reason);
      return;
    }
    case p::MessageType::kParamValue: {
      p::ParamValue m;
      if (decode(frame, &m)) emit paramValueReceived(m.param_id, m.value);
      return;
    }
    default:
      ++counters_.unexpected;
      emit frameRefused(p::Status::kWrongType,
                        QStringLiteral("%1 (seq %2): not a device → host message")
                            .arg(type_name(frame.header.type))
                            .arg(seq));
      return;
  }
}

}  // namespace ropegrip::studio::link
