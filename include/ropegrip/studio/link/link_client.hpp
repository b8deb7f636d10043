// The studio's command side of the link: the version handshake, commands
// with their sequence numbers tracked to an ack or nack (or a timeout), the
// sensing-table upload (table_chunk × N + table_commit, each waiting for its
// ack), a heartbeat so the firmware's link supervision stays quiet, and the
// emergency stop. Everything is asynchronous (signals and QTimers): it never
// waits on the device, so the UI thread never blocks. On a transport with a
// thread of its own (ThreadedTransport) the heartbeat runs on that thread,
// so that a long redraw cannot starve it. Qt Core only.
#pragma once

#include <QtCore/QByteArray>
#include <QtCore/QElapsedTimer>
#include <QtCore/QHash>
#include <QtCore/QIODevice>
#include <QtCore/QObject>
#include <QtCore/QPointer>
#include <QtCore/QString>
#include <QtCore/QTimer>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>

#include "ropegrip/protocol/messages.hpp"
#include "ropegrip/studio/link/link_reader.hpp"

namespace ropegrip::studio::link {

enum class LinkState {
  kDisconnected,  // no device
  kHandshaking,   // hello sent, waiting for the device's hello
  kConnected,     // the device answered with our protocol version
  kRefused,       // the device speaks another protocol version, or never answered
  kLost,          // the device vanished, closed or stopped taking bytes
};
QString describe_link_state(LinkState state);

enum class CommandKind {
  kStartGrasp,
  kStop,
  kOpen,
  kClearFault,
  kGetParam,
  kSetParam,
  kTableChunk,
  kTableCommit,
};
QString describe_command(CommandKind kind);

// A transport that writes from a thread of its own (the studio's threaded
// serial port). The link client then sends its heartbeat from that thread:
// the firmware faults after 1 s without a frame, and a redraw of the charts
// on a loaded machine can hold the UI thread that long.
class ThreadedTransport {
 public:
  virtual ~ThreadedTransport() = default;
  // Thread-safe; bytes go out in the order of the calls, whichever thread
  // calls. False: the transport cannot take them (closed).
  virtual bool queue_bytes(const char* data, qint64 size) = 0;
  // Calls `beat` on the transport's thread every interval_ms until
  // stop_heartbeat(), which returns once no beat runs or will run.
  virtual void start_heartbeat(std::function<void()> beat, int interval_ms) = 0;
  virtual void stop_heartbeat() = 0;
};

struct LinkOptions {
  int handshake_timeout_ms = 1000;  // per hello sent
  int handshake_attempts = 3;       // hellos sent before giving up
  int command_timeout_ms = 500;     // ack or nack due
  int table_timeout_ms = 2000;      // per table_chunk / table_commit (flash writes are slow)
  int heartbeat_ms = 250;           // while connected; 0: none. The firmware faults
                                    // after heartbeat_timeout_ms (1 s) without a frame.
  int emergency_retries = 3;        // stops resent while unconfirmed
  // On a ThreadedTransport the heartbeat goes on only while the client's own
  // thread has ticked within this: a studio that hangs for good still lets
  // the firmware time out and stop the gripper.
  int heartbeat_lease_ms = 5000;
};

class LinkClient : public QObject {
  Q_OBJECT

 public:
  explicit LinkClient(LinkOptions options = {}, QObject* parent = nullptr);
  ~LinkClient() override;

  LinkReader& reader() { return reader_; }
  const LinkOptions& options() const { return options_; }

  // Starts the handshake on an open device (not owned; it must outlive the
  // link or be closed first): attaches the reader and sends hello.
  void open_link(QIODevice* device);
  // Detaches from the device (does not close it); pending commands and an
  // upload fail with `reason`. State: disconnected.
  void close_link(const QString& reason = QStringLiteral("disconnected"));
  // The device is gone (a serial port error, the SIL exited): like
  // close_link, but the state is kLost and the message is `reason`.
  void device_lost(const QString& reason);

  LinkState state() const { return state_; }
  QString state_message() const { return state_message_; }
  // The device's hello (valid once connected).
  const protocol::Hello& peer() const { return peer_; }
  QString peer_firmware() const;

  // Commands: the sequence number sent, or nullopt with last_error() set
  // (not connected, a value the protocol refuses, the device not writable).
  std::optional<quint16> start_grasp_to_steps(std::int32_t target_microsteps, float speed_mm_per_s);
  std::optional<quint16> start_grasp_to_force(float force_limit_n, float speed_mm_per_s);
  std::optional<quint16> stop();
  std::optional<quint16> open_gripper();
  std::optional<quint16> clear_fault();
  std::optional<quint16> get_param(quint16 param_id);
  std::optional<quint16> set_param(quint16 param_id, float value);
  QString last_error() const { return last_error_; }
  int pending_commands() const { return static_cast<int>(pending_.size()); }
  // Heartbeats sent on this connection (from either thread).
  std::uint32_t heartbeats_sent() const { return tx_->heartbeats.load(); }

  // Checks the blob (sensing::parse_tables: magic, version, length, CRC,
  // values) and starts the upload; false with *error set if the blob is bad,
  // the device cannot take tables, or another upload runs.
  bool upload_tables(const QByteArray& blob, QString* error);
  bool uploading() const { return upload_.active; }
  void cancel_upload(const QString& reason);

  // Stop now, ahead of everything: cancels an upload, sends stop and resends
  // it until acked (emergency_retries). Reports through emergencyStopFinished.
  void emergency_stop();

 signals:
  void stateChanged(ropegrip::studio::link::LinkState state, const QString& message);
  void connected(const ropegrip::protocol::Hello& peer);
  void commandFinished(quint16 sequence, ropegrip::studio::link::CommandKind kind, bool ok,
                       const QString& message);
  void tableUploadProgress(qint64 sent_bytes, qint64 total_bytes);
  void tableUploadFinished(bool ok, const QString& message);
  void emergencyStopFinished(bool confirmed, const QString& message);
  // One line for the operator's log (handshake, nacks, timeouts, ...).
  void logMessage(const QString& line);

 private:
  struct Pending {
    CommandKind kind;
    qint64 deadline_ms;
    QString what;  // "stop (seq 12)"
    // Past the deadline: the bytes received by then (decoded + backlog);
    // the timeout counts once the reader has decoded that far.
    std::optional<std::uint64_t> received_by_deadline;
  };
  struct Upload {
    bool active = false;
    QByteArray blob;
    qint64 offset = 0;        // bytes acked so far
    qint64 chunk_bytes = 0;   // of the chunk in flight
    bool committing = false;  // the commit is in flight
    quint16 sequence = 0;     // of the frame in flight
  };

  // The transmit side shared with a ThreadedTransport's heartbeat thread: a
  // frame's sequence number is taken and its bytes queued under one lock,
  // so the device sees the numbers in order whichever thread sent.
  struct TxShared {
    std::mutex mutex;
    quint16 next_sequence = 0;                  // under mutex
    std::atomic<int> last_device_sequence{-1};  // -1: none yet
    std::atomic<qint64> lease_until_ms{0};      // on clock
    std::atomic<std::uint32_t> heartbeats{0};
    QElapsedTimer clock;
  };
  // Called with the frame's sequence number before its bytes are written:
  // a device (or a loopback) may answer during the write.
  using BeforeWrite = std::function<void(quint16)>;

  template <class Message>
  std::optional<quint16> send(const Message& message, const BeforeWrite& before_write = {});
  // send() with the frame tracked in pending_ under `what` ("stop (seq 12)")
  // until its ack, nack or timeout; untracked again if it was not sent.
  template <class Message>
  std::optional<quint16> send_tracked(const Message& message, CommandKind kind, int timeout_ms,
                                      const QString& what, const BeforeWrite& also_before_write);
  template <class Message>
  std::optional<quint16> command(const Message& message, CommandKind kind, int timeout_ms,
                                 const BeforeWrite& also_before_write = {});
  static protocol::Ack heartbeat_of(const TxShared& tx);
  void detach_device();
  void start_threaded_heartbeat();
  void renew_heartbeat_lease();
  void set_state(LinkState state, const QString& message);
  void send_hello();
  void on_hello(const protocol::Hello& hello);
  void on_version_mismatch(int peer_version);
  void on_ack(quint16 sequence);
  void on_nack(quint16 sequence, protocol::NackReason reason);
  void on_tick();
  // A deadline passed: true once everything received by then is decoded
  // (the reader may lag behind a fast stream; an answer in its backlog is
  // no timeout). *mark keeps the byte count from the first call.
  bool caught_up_since_deadline(std::optional<std::uint64_t>* mark) const;
  void fail_all(const QString& reason);
  void send_next_table_frame();
  void finish_upload(bool ok, const QString& message);
  void finish_command(quint16 sequence, bool ok, const QString& message);
  void on_device_frame(quint16 sequence);
  void on_frame_refused(protocol::Status status, const QString& message);

  LinkOptions options_;
  LinkReader reader_;
  QPointer<QIODevice> device_;
  ThreadedTransport* threaded_ = nullptr;  // device_ as a threaded transport, or none
  std::shared_ptr<TxShared> tx_ = std::make_shared<TxShared>();
  LinkState state_ = LinkState::kDisconnected;
  QString state_message_ = QStringLiteral("not connected");
  protocol::Hello peer_;
  QString last_error_;
  QHash<quint16, Pending> pending_;
  Upload upload_;
  int hellos_sent_ = 0;
  qint64 handshake_deadline_ms_ = 0;
  std::optional<std::uint64_t> handshake_received_by_deadline_;
  qint64 next_heartbeat_ms_ = 0;
  std::optional<quint16> emergency_sequence_;
  int emergency_sent_ = 0;
  static constexpr int kRefusalsLoggedInFull = 10;
  int refused_logged_ = 0;
  QElapsedTimer clock_;
  QTimer tick_;
};

}  // namespace ropegrip::studio::link
