// Test doubles of the studio's link: a duplex in-memory QIODevice (what the
// host writes is kept, what the "device" sends is injected and announced with
// readyRead), a scripted gripper that decodes the host's frames and answers
// them, and frame builders from the protocol library.
#pragma once

#include <QtCore/QByteArray>
#include <QtCore/QCoreApplication>
#include <QtCore/QIODevice>
#include <array>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <vector>

#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/protocol/messages.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::studio::testing {

// One QCoreApplication for the test process (QTimers and signals need it).
inline void ensure_core_app() {
  if (QCoreApplication::instance()) return;
  static int argc = 1;
  static char arg0[] = "studio_test";
  static char* argv[] = {arg0, nullptr};
  static QCoreApplication* app = new QCoreApplication(argc, argv);
  (void)app;
}

template <class Message>
QByteArray frame_of(const Message& message, std::uint16_t sequence) {
  std::array<std::uint8_t, protocol::kMaxFrameBytes> out{};
  const protocol::EncodeResult r =
      protocol::encode_message(message, sequence, out.data(), out.size());
  if (r.status != protocol::Status::kOk) throw std::runtime_error("frame_of: encode failed");
  return QByteArray(reinterpret_cast<const char*>(out.data()), static_cast<qsizetype>(r.size));
}

// A frame as the encoder would make it, but with any header version and a
// raw body (values the encoder refuses).
inline QByteArray raw_frame(std::uint8_t version, std::uint8_t type, std::uint16_t sequence,
                            const QByteArray& body) {
  // A fixed array: GCC 12 warns falsely (-Wnull-dereference) on a fresh vector.
  std::array<std::uint8_t, protocol::kMaxPayloadBytes> payload{};
  const std::size_t body_bytes = static_cast<std::size_t>(body.size());
  if (body_bytes > protocol::kMaxBodyBytes) throw std::runtime_error("raw_frame: body too long");
  payload[0] = version;
  payload[1] = type;
  payload[2] = static_cast<std::uint8_t>(sequence);
  payload[3] = static_cast<std::uint8_t>(sequence >> 8);
  payload[4] = static_cast<std::uint8_t>(body_bytes);
  payload[5] = static_cast<std::uint8_t>(body_bytes >> 8);
  std::copy(body.begin(), body.end(), payload.begin() + protocol::kHeaderBytes);
  std::size_t size = protocol::kHeaderBytes + body_bytes;
  const std::uint32_t crc = sensing::crc32(payload.data(), size);
  for (int b = 0; b < 4; ++b) payload[size++] = static_cast<std::uint8_t>(crc >> (8 * b));
  std::array<std::uint8_t, protocol::kMaxFrameBytes> cobs{};
  const protocol::EncodeResult r =
      protocol::cobs_encode(payload.data(), size, cobs.data(), cobs.size());
  QByteArray out(1, '\0');
  out.append(reinterpret_cast<const char*>(cobs.data()), static_cast<qsizetype>(r.size));
  out.append('\0');
  return out;
}

template <class Message>
QByteArray body_of(const Message& message) {
  std::array<std::uint8_t, protocol::kMaxBodyBytes> out{};
  const protocol::EncodeResult r = protocol::encode_body(message, out.data(), out.size());
  return QByteArray(reinterpret_cast<const char*>(out.data()), static_cast<qsizetype>(r.size));
}

inline protocol::Hello device_hello(const char* firmware = "ropegrip-0.1.0",
                                    std::uint32_t capabilities = protocol::kCapabilityTableUpload |
                                                                 protocol::kCapabilityModelMethod) {
  protocol::Hello h;
  for (std::size_t i = 0; firmware[i] != '\0' && i < protocol::kFirmwareVersionBytes; ++i)
    h.firmware_version[i] = firmware[i];
  h.capabilities = capabilities;
  return h;
}

// Duplex in-memory device. Sequential; reads what inject() gave it.
class FakeDevice : public QIODevice {
 public:
  FakeDevice() { open(QIODevice::ReadWrite | QIODevice::Unbuffered); }
  bool isSequential() const override { return true; }
  qint64 bytesAvailable() const override { return incoming_.size() + QIODevice::bytesAvailable(); }

  // Bytes from the device to the host.
  void inject(const QByteArray& bytes) {
    incoming_.append(bytes);
    emit readyRead();
  }
  // Bytes that arrived but are not announced yet (a reader that lags
  // behind its port's buffer); announce() sends the readyRead.
  void inject_quietly(const QByteArray& bytes) { incoming_.append(bytes); }
  void announce() { emit readyRead(); }
  // The device vanishes: no more data (like a pty whose other end closed).
  void end() { emit readChannelFinished(); }
  // Make the host's writes fail (a port that stopped taking bytes).
  void fail_writes(bool on) { fail_writes_ = on; }

  QByteArray written;  // every byte the host wrote
  std::function<void(const QByteArray&)> on_write;

 protected:
  qint64 readData(char* data, qint64 max) override {
    const qint64 n = std::min<qint64>(max, incoming_.size());
    std::copy(incoming_.constData(), incoming_.constData() + n, data);
    incoming_.remove(0, static_cast<qsizetype>(n));
    return n;
  }
  qint64 writeData(const char* data, qint64 size) override {
    if (fail_writes_) {
      setErrorString(QStringLiteral("fake write failure"));
      return -1;
    }
    const QByteArray chunk(data, static_cast<qsizetype>(size));
    written.append(chunk);
    if (on_write) on_write(chunk);
    return size;
  }

 private:
  QByteArray incoming_;
  bool fail_writes_ = false;
};

// Decodes the host's frames (written to a FakeDevice) and hands each to
// `answer`, which may inject replies.
class FakeGripper {
 public:
  explicit FakeGripper(FakeDevice& device) : device_(device) {
    device.on_write = [this](const QByteArray& bytes) {
      for (char c : bytes) {
        if (decoder_.push(static_cast<std::uint8_t>(c)) != protocol::Status::kFrame) continue;
        const protocol::Frame& f = decoder_.frame();
        Received r{f.header,
                   QByteArray(reinterpret_cast<const char*>(f.body), f.header.body_length)};
        received.push_back(r);
        if (answer) answer(f);
      }
    };
  }
  template <class Message>
  void send(const Message& message) {
    device_.inject(frame_of(message, sequence_++));
  }
  void ack(std::uint16_t sequence) {
    protocol::Ack a;
    a.acked_sequence = sequence;
    send(a);
  }
  void nack(std::uint16_t sequence, protocol::NackReason reason) {
    protocol::Nack n;
    n.nacked_sequence = sequence;
    n.reason = reason;
    send(n);
  }
  int count(protocol::MessageType type) const {
    int n = 0;
    for (const Received& r : received) n += r.header.type == type ? 1 : 0;
    return n;
  }

  struct Received {
    protocol::FrameHeader header;
    QByteArray body;
  };
  std::vector<Received> received;
  std::function<void(const protocol::Frame&)> answer;

 private:
  FakeDevice& device_;
  std::array<std::uint8_t, protocol::kMaxPayloadBytes> buffer_{};
  protocol::FrameDecoder decoder_{buffer_.data(), buffer_.size()};
  std::uint16_t sequence_ = 0;
};

// A telemetry frame of a grasp in progress: forces that rise with k.
inline protocol::Telemetry synthetic_telemetry(int k) {
  protocol::Telemetry t;
  t.time_us = 1000u * static_cast<std::uint32_t>(k);
  t.state = k < 100 ? protocol::GripperState::kClosing : protocol::GripperState::kContact;
  t.microsteps = 40 * k;
  for (int i = 0; i < protocol::kFingerCount; ++i) {
    protocol::FingerTelemetry& f = t.fingers[static_cast<std::size_t>(i)];
    f.adc_code = static_cast<std::uint16_t>(2000 + k + i);
    const bool contact = k >= 100 + 10 * i;
    f.contact = contact ? 1 : 0;
    f.node = static_cast<std::int16_t>(contact ? 12 + i : 0);
    f.position_mm = contact ? 20.0f + static_cast<float>(i) : 0.0f;
    f.force_n = contact ? 0.01f * static_cast<float>(k - 100 - 10 * i) * (1.0f + 0.1f * i) : 0.0f;
    f.confidence = contact ? 0.9f : 0.0f;
    f.flags = 0;
  }
  return t;
}

inline protocol::PlantTruth synthetic_truth(const protocol::Telemetry& t) {
  protocol::PlantTruth p;
  p.time_us = t.time_us;
  for (int i = 0; i < protocol::kFingerCount; ++i) {
    const protocol::FingerTelemetry& f = t.fingers[static_cast<std::size_t>(i)];
    protocol::FingerTruth& r = p.fingers[static_cast<std::size_t>(i)];
    r.reference_force_n = f.force_n * 1.02f;
    r.true_force_n = f.force_n * 1.01f;
    r.true_position_mm = f.position_mm;
    r.in_contact = f.contact;
  }
  return p;
}

}  // namespace ropegrip::studio::testing
