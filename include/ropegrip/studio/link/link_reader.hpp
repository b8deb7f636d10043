// The studio's receive path (DESIGN.md §6): bytes from any QIODevice (a
// QSerialPort, a pty, a QProcess, a QBuffer in the tests) → the protocol
// library's byte-at-a-time FrameDecoder → one typed Qt signal per message.
// It reads only what readyRead announces, so it never blocks the thread it
// lives in (the UI thread in the studio), and it reads for at most its read
// budget per event before letting the event loop run: a stream faster than
// the thread can decode (a loaded machine) must delay the plots, never the
// link's heartbeat and command timeouts, which are timers on the same
// thread. Qt Core only.
#pragma once

#include <QtCore/QIODevice>
#include <QtCore/QObject>
#include <QtCore/QPointer>
#include <QtCore/QString>
#include <QtCore/QTimer>
#include <array>
#include <cstdint>

#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/protocol/messages.hpp"

namespace ropegrip::studio::link {

// The decoder's counters (docs/protocol.md §3) plus what the reader adds.
struct LinkCounters {
  protocol::DecoderCounters decoder;
  std::uint64_t bytes = 0;             // bytes received
  std::uint32_t telemetry_frames = 0;  // telemetry frames decoded
  std::uint32_t bad_messages = 0;      // framing fine, decode_message refused the body
  std::uint32_t unexpected = 0;        // a host → device type (or the HIL pair) from the device

  // Frames refused for any reason (decoder errors and bad or unexpected messages).
  std::uint32_t refused() const { return decoder.errors() + bad_messages + unexpected; }
};

// A short description of a decoder status: "bad CRC", "unknown type", ...
QString describe_status(protocol::Status status);
QString describe_nack_reason(protocol::NackReason reason);
QString describe_state(protocol::GripperState state);

class LinkReader : public QObject {
  Q_OBJECT

 public:
  explicit LinkReader(QObject* parent = nullptr);

  // Reads from `device` (not owned; it must be open for reading) from now
  // on; nullptr detaches. Drops any partial frame of the previous device.
  void attach(QIODevice* device);
  QIODevice* device() const { return device_; }

  // Bytes as if they had been read from the device (tests, benchmarks, replay).
  void feed(const char* data, qint64 size);

  const LinkCounters& counters() const { return counters_; }
  void reset_counters();

  // How long one readyRead may decode before the rest waits for the next
  // pass of the event loop; 0: one read (4 KB) per pass. The default keeps
  // the 20 ms timers of the link client on time.
  static constexpr int kDefaultReadBudgetMs = 10;
  void set_read_budget_ms(int ms) { read_budget_ms_ = ms < 0 ? 0 : ms; }
  int read_budget_ms() const { return read_budget_ms_; }

 signals:
  void helloReceived(const ropegrip::protocol::Hello& hello);
  void telemetryReceived(const ropegrip::protocol::Telemetry& telemetry, quint16 sequence);
  void plantTruthReceived(const ropegrip::protocol::PlantTruth& truth, quint16 sequence);
  void eventReceived(const ropegrip::protocol::Event& event, quint16 sequence);
  void ackReceived(quint16 acked_sequence);
  void nackReceived(quint16 nacked_sequence, ropegrip::protocol::NackReason reason);
  void paramValueReceived(quint16 param_id, float value);
  // A frame refused by the decoder or a message refused by decode_message:
  // what and why ("telemetry (seq 12): bad value"). Counted in counters().
  void frameRefused(ropegrip::protocol::Status status, const QString& message);
  // A CRC-valid frame whose header carries another protocol version.
  void versionMismatch(int peer_version);
  // The device's read channel ended (EOF, the process exited) or the device
  // was closed: nothing more will come from it.
  void deviceClosed(const QString& reason);

 private:
  enum class Drain { kWithinBudget, kAll };
  void read_available(Drain drain = Drain::kWithinBudget);
  void handle_frame(const protocol::Frame& frame);
  template <class Message>
  bool decode(const protocol::Frame& frame, Message* out);

  QPointer<QIODevice> device_;
  std::array<std::uint8_t, protocol::kMaxPayloadBytes> buffer_{};
  protocol::FrameDecoder decoder_{buffer_.data(), buffer_.size()};
  LinkCounters counters_;
  bool closed_reported_ = false;
  int read_budget_ms_ = kDefaultReadBudgetMs;
  QTimer read_more_;  // the rest of a read cut short by the budget
};

}  // namespace ropegrip::studio::link
