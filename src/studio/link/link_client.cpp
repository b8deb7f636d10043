#include "ropegrip/studio/link/link_client.hpp"

#include <QtCore/QIODevice>
#include <algorithm>
#include <array>
#include <cstring>

#include "ropegrip/firmware/core/params.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::studio::link {
namespace p = ropegrip::protocol;

QString describe_link_state(LinkState state) {
  switch (state) {
    case LinkState::kDisconnected:
      return QStringLiteral("disconnected");
    case LinkState::kHandshaking:
      return QStringLiteral("handshaking");
    case LinkState::kConnected:
      return QStringLiteral("connected");
    case LinkState::kRefused:
      return QStringLiteral("refused");
    case LinkState::kLost:
      return QStringLiteral("lost");
  }
  return QStringLiteral("state %1").arg(static_cast<int>(state));
}

QString describe_command(CommandKind kind) {
  switch (kind) {
    case CommandKind::kStartGrasp:
      return QStringLiteral("start_grasp");
    case CommandKind::kStop:
      return QStringLiteral("stop");
    case CommandKind::kOpen:
      return QStringLiteral("open");
    case CommandKind::kClearFault:
      return QStringLiteral("clear_fault");
    case CommandKind::kGetParam:
      return QStringLiteral("get_param");
    case CommandKind::kSetParam:
      return QStringLiteral("set_param");
    case CommandKind::kTableChunk:
      return QStringLiteral("table_chunk");
    case CommandKind::kTableCommit:
      return QStringLiteral("table_commit");
  }
  return QStringLiteral("command %1").arg(static_cast<int>(kind));
}

namespace {
constexpr int kTickMs = 20;
}

LinkClient::LinkClient(LinkOptions options, QObject* parent)
    : QObject(parent), options_(options), reader_(this) {
  clock_.start();
  tx_->clock.start();
  tick_.setInterval(kTickMs);
  connect(&tick_, &QTimer::timeout, this, &LinkClient::on_tick);
  connect(&reader_, &LinkReader::helloReceived, this, &LinkClient::on_hello);
  connect(&reader_, &LinkReader::versionMismatch, this, &LinkClient::on_version_mismatch);
  connect(&reader_, &LinkReader::ackReceived, this, &LinkClient::on_ack);
  connect(&reader_, &LinkReader::nackReceived, this, &LinkClient::on_nack);
  connect(&reader_, &LinkReader::deviceClosed, this, &LinkClient::device_lost);
  connect(&reader_, &LinkReader::telemetryReceived, this,
          [this](const p::Telemetry&, quint16 seq) { on_device_frame(seq); });
  connect(&reader_, &LinkReader::plantTruthReceived, this,
          [this](const p::PlantTruth&, quint16 seq) { on_device_frame(seq); });
  connect(&reader_, &LinkReader::eventReceived, this,
          [this](const p::Event&, quint16 seq) { on_device_frame(seq); });
  connect(&reader_, &LinkReader::frameRefused, this, &LinkClient::on_frame_refused);
}

LinkClient::~LinkClient() {
  // The heartbeat thread holds only tx_ (shared); stop it beating for a
  // client that is gone.
  if (device_ && threaded_) threaded_->stop_heartbeat();
}

void LinkClient::on_frame_refused(p::Status, const QString& message) {
  // Each refusal is counted (reader().counters()); the log names the first
  // few of a connection and then every 100th, so line noise cannot flood it.
  ++refused_logged_;
  if (refused_logged_ <= kRefusalsLoggedInFull || refused_logged_ % 100 == 0)
    emit logMessage(
        QStringLiteral("%1 (refusal %2 of this connection)").arg(message).arg(refused_logged_));
}

QString LinkClient::peer_firmware() const {
  return QString::fromLatin1(peer_.firmware_version.data());
}

void LinkClient::set_state(LinkState state, const QString& message) {
  const bool changed = state != state_ || message != state_message_;
  state_ = state;
  state_message_ = message;
  if (state == LinkState::kHandshaking || state == LinkState::kConnected) {
    if (!tick_.isActive()) tick_.start();
  } else {
    tick_.stop();
  }
  if (changed) {
    emit logMessage(QStringLiteral("link %1: %2").arg(describe_link_state(state), message));
    emit stateChanged(state, message);
  }
}

void LinkClient::open_link(QIODevice* device) {
  if (device_) close_link(QStringLiteral("reconnecting"));
  if (!device || !device->isOpen() || !device->isWritable()) {
    set_state(LinkState::kLost,
              device ? QStringLiteral("the device is not open for reading and writing: %1")
                           .arg(device->errorString())
                     : QStringLiteral("no device"));
    return;
  }
  device_ = device;
  threaded_ = dynamic_cast<ThreadedTransport*>(device);
  peer_ = {};
  tx_->last_device_sequence = -1;
  tx_->heartbeats = 0;
  hellos_sent_ = 0;
  refused_logged_ = 0;
  reader_.reset_counters();
  set_state(LinkState::kHandshaking, QStringLiteral("hello sent, waiting for the device's hello"));
  reader_.attach(device);  // may already deliver the device's hello
  if (state_ == LinkState::kHandshaking) send_hello();
}

void LinkClient::send_hello() {
  p::Hello hello;
  const char kName[] = "ropegrip-studio";
  std::memcpy(hello.firmware_version.data(), kName, sizeof kName);
  hello.capabilities = 0;
  ++hellos_sent_;
  handshake_deadline_ms_ = clock_.elapsed() + options_.handshake_timeout_ms;
  handshake_received_by_deadline_.reset();
  send(hello);
}

void LinkClient::fail_all(const QString& reason) {
  if (upload_.active) finish_upload(false, QStringLiteral("table upload aborted: %1").arg(reason));
  const QList<quint16> sequences = pending_.keys();
  for (quint16 seq : sequences) finish_command(seq, false, reason);
  if (emergency_sequence_) {
    emergency_sequence_.reset();
    emit emergencyStopFinished(false,
                               QStringLiteral("emergency stop not confirmed: %1").arg(reason));
  }
}

void LinkClient::detach_device() {
  reader_.attach(nullptr);
  if (device_ && threaded_) threaded_->stop_heartbeat();
  threaded_ = nullptr;
  device_ = nullptr;
}

void LinkClient::close_link(const QString& reason) {
  detach_device();
  fail_all(reason);
  set_state(LinkState::kDisconnected, reason);
}

void LinkClient::device_lost(const QString& reason) {
  if (state_ == LinkState::kDisconnected || state_ == LinkState::kLost) return;
  detach_device();
  fail_all(QStringLiteral("link lost: %1").arg(reason));
  set_state(LinkState::kLost, reason);
}

namespace {

// Encodes `message` under tx's next sequence number, takes the number (a
// frame sent during the write gets the next one) and hands the bytes to
// `write`. The caller holds tx.mutex when another thread sends too.
template <class Tx, class Message, class Write>
p::Status encode_next(Tx& tx, const Message& message, quint16* sequence, Write&& write) {
  std::array<std::uint8_t, p::kMaxFrameBytes> frame{};
  *sequence = tx.next_sequence;
  const p::EncodeResult r = p::encode_message(message, *sequence, frame.data(), frame.size());
  if (r.status != p::Status::kOk) return r.status;
  ++tx.next_sequence;
  write(reinterpret_cast<const char*>(frame.data()), static_cast<qint64>(r.size));
  return p::Status::kOk;
}

}  // namespace

template <class Message>
std::optional<quint16> LinkClient::send(const Message& message, const BeforeWrite& before_write) {
  if (!device_) {
    last_error_ = QStringLiteral("not connected");
    return std::nullopt;
  }
  bool written = false;
  quint16 seq = 0;
  p::Status status = p::Status::kOk;
  {
    // Only a threaded transport's heartbeat takes numbers on another
    // thread; a plain device may call back into send() during its write.
    std::unique_lock<std::mutex> lock(tx_->mutex, std::defer_lock);
    if (threaded_) lock.lock();
    status = encode_next(*tx_, message, &seq, [&](const char* bytes, qint64 size) {
      if (before_write) before_write(seq);
      written =
          threaded_ ? threaded_->queue_bytes(bytes, size) : device_->write(bytes, size) == size;
    });
  }
  if (status != p::Status::kOk) {
    last_error_ =
        QStringLiteral("the protocol refuses this message: %1").arg(describe_status(status));
    return std::nullopt;
  }
  if (!written) {
    last_error_ = QStringLiteral("cannot write to the device: %1")
                      .arg(device_ ? device_->errorString() : QStringLiteral("closed"));
    device_lost(last_error_);
    return std::nullopt;
  }
  return seq;
}

p::Ack LinkClient::heartbeat_of(const TxShared& tx) {
  // An ack of the device's last frame: any valid frame is a heartbeat, and
  // the firmware answers none of the host's acks.
  p::Ack beat;
  beat.acked_sequence = static_cast<quint16>(std::max(0, tx.last_device_sequence.load()));
  return beat;
}

void LinkClient::renew_heartbeat_lease() {
  tx_->lease_until_ms = tx_->clock.elapsed() + options_.heartbeat_lease_ms;
}

void LinkClient::start_threaded_heartbeat() {
  if (!threaded_ || options_.heartbeat_ms <= 0) return;
  renew_heartbeat_lease();
  // Runs on the transport's thread: it touches only tx_ and the transport.
  threaded_->start_heartbeat(
      [tx = tx_, transport = threaded_] {
        if (tx->clock.elapsed() > tx->lease_until_ms.load()) return;  // our thread hangs
        const std::lock_guard<std::mutex> lock(tx->mutex);
        quint16 seq = 0;
        // A closed transport refuses the bytes: the client hears of it from the port.
        encode_next(*tx, heartbeat_of(*tx), &seq, [&](const char* bytes, qint64 size) {
          if (transport->queue_bytes(bytes, size)) ++tx->heartbeats;
        });
      },
      options_.heartbeat_ms);
}

template <class Message>
std::optional<quint16> LinkClient::send_tracked(const Message& message, CommandKind kind,
                                                int timeout_ms, const QString& what,
                                                const BeforeWrite& also_before_write) {
  // Tracked before the write: a device (or a loopback) may answer at once.
  std::optional<quint16> tracked;
  const std::optional<quint16> seq = send(message, [&](quint16 next) {
    tracked = next;
    pending_.insert(next, Pending{kind, clock_.elapsed() + timeout_ms,
                                  QStringLiteral("%1 (seq %2)").arg(what).arg(next), std::nullopt});
    if (also_before_write) also_before_write(next);
  });
  if (!seq && tracked) pending_.remove(*tracked);
  return seq;
}

template <class Message>
std::optional<quint16> LinkClient::command(const Message& message, CommandKind kind, int timeout_ms,
                                           const BeforeWrite& also_before_write) {
  if (state_ != LinkState::kConnected) {
    last_error_ = QStringLiteral("%1: not connected (link %2: %3)")
                      .arg(describe_command(kind), describe_link_state(state_), state_message_);
    return std::nullopt;
  }
  if (p::check_message(message) != p::Status::kOk) {
    last_error_ = QStringLiteral("%1: a value the protocol refuses (docs/protocol.md §4)")
                      .arg(describe_command(kind));
    return std::nullopt;
  }
  const std::optional<quint16> seq =
      send_tracked(message, kind, timeout_ms, describe_command(kind), also_before_write);
  if (!seq) last_error_ = QStringLiteral("%1: %2").arg(describe_command(kind), last_error_);
  return seq;
}

namespace {
QString busy_uploading(const char* what) {
  return QStringLiteral("%1: a table upload is running; wait for it or cancel it").arg(what);
}
}  // namespace

std::optional<quint16> LinkClient::start_grasp_to_steps(std::int32_t target_microsteps,
                                                        float speed_mm_per_s) {
  if (upload_.active) {
    last_error_ = busy_uploading("start_grasp");
    return std::nullopt;
  }
  p::StartGrasp m;
  m.mode = p::GraspMode::kToStepTarget;
  m.target_microsteps = target_microsteps;
  m.speed_mm_per_s = speed_mm_per_s;
  return command(m, CommandKind::kStartGrasp, options_.command_timeout_ms);
}

std::optional<quint16> LinkClient::start_grasp_to_force(float force_limit_n, float speed_mm_per_s) {
  if (upload_.active) {
    last_error_ = busy_uploading("start_grasp");
    return std::nullopt;
  }
  if (!(force_limit_n > 0.0f)) {
    last_error_ = QStringLiteral("start_grasp: force limit = %1 N; expected a positive force")
                      .arg(static_cast<double>(force_limit_n));
    return std::nullopt;
  }
  p::StartGrasp m;
  m.mode = p::GraspMode::kToForceLimit;
  m.force_limit_n = force_limit_n;
  m.speed_mm_per_s = speed_mm_per_s;
  return command(m, CommandKind::kStartGrasp, options_.command_timeout_ms);
}

std::optional<quint16> LinkClient::stop() {
  return command(p::Stop{}, CommandKind::kStop, options_.command_timeout_ms);
}

std::optional<quint16> LinkClient::open_gripper() {
  if (upload_.active) {
    last_error_ = busy_uploading("open");
    return std::nullopt;
  }
  return command(p::Open{}, CommandKind::kOpen, options_.command_timeout_ms);
}

std::optional<quint16> LinkClient::clear_fault() {
  return command(p::ClearFault{}, CommandKind::kClearFault, options_.command_timeout_ms);
}

std::optional<quint16> LinkClient::get_param(quint16 param_id) {
  p::GetParam m;
  m.param_id = param_id;
  return command(m, CommandKind::kGetParam, options_.command_timeout_ms);
}

std::optional<quint16> LinkClient::set_param(quint16 param_id, float value) {
  // The firmware faults after heartbeat_timeout_ms without a host frame,
  // and this client beats every heartbeat_ms: a timeout within two beats
  // would fault the gripper on the studio's own schedule.
  const auto heartbeat_id =
      static_cast<quint16>(ropegrip::firmware::core::ParamId::kHeartbeatTimeoutMs);
  if (param_id == heartbeat_id && options_.heartbeat_ms > 0 && value > 0.0f &&
      value < 2.0f * static_cast<float>(options_.heartbeat_ms)) {
    last_error_ = QStringLiteral(
                      "set_param: heartbeat_timeout_ms = %1 ms is below %2 ms, twice this "
                      "studio's heartbeat (%3 ms): the gripper would fault between beats "
                      "(0 turns the supervision off)")
                      .arg(static_cast<double>(value))
                      .arg(2 * options_.heartbeat_ms)
                      .arg(options_.heartbeat_ms);
    return std::nullopt;
  }
  p::SetParam m;
  m.param_id = param_id;
  m.value = value;
  return command(m, CommandKind::kSetParam, options_.command_timeout_ms);
}

bool LinkClient::upload_tables(const QByteArray& blob, QString* error) {
  auto refuse = [&](const QString& message) {
    if (error) *error = message;
    last_error_ = message;
    return false;
  };
  if (upload_.active) return refuse(QStringLiteral("a table upload is already running"));
  if (blob.isEmpty()) return refuse(QStringLiteral("table blob: the file is empty"));
  sensing::SensingTables tables;
  const sensing::TablesCheck check =
      sensing::parse_tables(reinterpret_cast<const std::uint8_t*>(blob.constData()),
                            static_cast<std::size_t>(blob.size()), &tables);
  if (check.status != sensing::TablesStatus::kOk) {
    QString where;
    if (check.field && *check.field) {
      where = QStringLiteral(", field %1").arg(QString::fromLatin1(check.field));
      if (check.index >= 0) where += QStringLiteral("[%1]").arg(check.index);
    }
    return refuse(QStringLiteral("table blob (%1 bytes): %2%3; expected a blob written by "
                                 "`ropegrip tables --blob FILE`")
                      .arg(blob.size())
                      .arg(QString::fromLatin1(sensing::to_string(check.status)), where));
  }
  if (state_ != LinkState::kConnected) {
    return refuse(QStringLiteral("table upload: not connected (link %1: %2)")
                      .arg(describe_link_state(state_), state_message_));
  }
  if ((peer_.capabilities & p::kCapabilityTableUpload) == 0) {
    return refuse(QStringLiteral("table upload: the device (%1) does not announce table upload "
                                 "in its hello (capabilities 0x%2)")
                      .arg(peer_firmware())
                      .arg(peer_.capabilities, 8, 16, QLatin1Char('0')));
  }
  upload_ = {};
  upload_.active = true;
  upload_.blob = blob;
  emit logMessage(QStringLiteral("table upload: %1 bytes in %2 chunks")
                      .arg(blob.size())
                      .arg((blob.size() + p::kMaxTableChunkBytes - 1) / p::kMaxTableChunkBytes));
  emit tableUploadProgress(0, blob.size());
  send_next_table_frame();
  return true;
}

void LinkClient::send_next_table_frame() {
  const qint64 total = upload_.blob.size();
  std::optional<quint16> seq;
  if (upload_.offset < total) {
    p::TableChunk m;
    m.offset = static_cast<std::uint32_t>(upload_.offset);
    m.total_bytes = static_cast<std::uint32_t>(total);
    upload_.chunk_bytes =
        std::min<qint64>(static_cast<qint64>(p::kMaxTableChunkBytes), total - upload_.offset);
    m.data_bytes = static_cast<std::uint8_t>(upload_.chunk_bytes);
    std::memcpy(m.data.data(), upload_.blob.constData() + upload_.offset,
                static_cast<std::size_t>(upload_.chunk_bytes));
    // Before the write: the ack may come at once.
    seq = command(m, CommandKind::kTableChunk, options_.table_timeout_ms,
                  [this](quint16 next) { upload_.sequence = next; });
  } else {
    p::TableCommit m;
    m.total_bytes = static_cast<std::uint32_t>(total);
    m.crc32 = sensing::crc32(reinterpret_cast<const std::uint8_t*>(upload_.blob.constData()),
                             static_cast<std::size_t>(total));
    upload_.committing = true;
    seq = command(m, CommandKind::kTableCommit, options_.table_timeout_ms,
                  [this](quint16 next) { upload_.sequence = next; });
  }
  if (!seq) finish_upload(false, QStringLiteral("table upload: %1").arg(last_error_));
}

void LinkClient::finish_upload(bool ok, const QString& message) {
  if (!upload_.active) return;
  const quint16 in_flight = upload_.sequence;
  upload_ = {};
  pending_.remove(in_flight);
  emit logMessage(message);
  emit tableUploadFinished(ok, message);
}

void LinkClient::cancel_upload(const QString& reason) {
  finish_upload(false, QStringLiteral("table upload cancelled: %1").arg(reason));
}

void LinkClient::finish_command(quint16 sequence, bool ok, const QString& message) {
  const auto it = pending_.find(sequence);
  if (it == pending_.end()) return;
  const Pending done = it.value();
  pending_.erase(it);
  if (!ok) emit logMessage(message);
  emit commandFinished(sequence, done.kind, ok, message);
  const bool table =
      done.kind == CommandKind::kTableChunk || done.kind == CommandKind::kTableCommit;
  if (!table || !upload_.active || sequence != upload_.sequence) return;
  if (!ok) {
    finish_upload(false, QStringLiteral("table upload failed at byte %1 of %2: %3")
                             .arg(upload_.offset)
                             .arg(upload_.blob.size())
                             .arg(message));
    return;
  }
  if (upload_.committing) {
    finish_upload(
        true,
        QStringLiteral("table upload: %1 bytes committed and accepted").arg(upload_.blob.size()));
    return;
  }
  upload_.offset += upload_.chunk_bytes;
  emit tableUploadProgress(upload_.offset, upload_.blob.size());
  send_next_table_frame();
}

void LinkClient::emergency_stop() {
  if (upload_.active) cancel_upload(QStringLiteral("emergency stop"));
  if (!device_) {
    emit emergencyStopFinished(
        false, QStringLiteral("EMERGENCY STOP: no link to the gripper (%1): cut its power")
                   .arg(state_message_));
    return;
  }
  if (!emergency_sequence_) emergency_sent_ = 0;
  ++emergency_sent_;
  // Tracked before the write (the ack may come at once); sent whatever the
  // link state (a handshake may still be running).
  const std::optional<quint16> sent = send_tracked(
      p::Stop{}, CommandKind::kStop, options_.command_timeout_ms, QStringLiteral("emergency stop"),
      [this](quint16 next) { emergency_sequence_ = next; });
  if (sent) {
    emit logMessage(
        QStringLiteral("EMERGENCY STOP sent (seq %1, attempt %2)").arg(*sent).arg(emergency_sent_));
  } else {
    if (!emergency_sequence_) return;  // device_lost() has reported it
    emergency_sequence_.reset();
    emit emergencyStopFinished(
        false,
        QStringLiteral("EMERGENCY STOP not sent: %1: cut the gripper's power").arg(last_error_));
  }
}

void LinkClient::on_hello(const p::Hello& hello) {
  if (hello.protocol_version != p::kProtocolVersion) {
    on_version_mismatch(hello.protocol_version);
    return;
  }
  const bool again = state_ == LinkState::kConnected;
  peer_ = hello;
  if (again) {
    emit logMessage(
        QStringLiteral("the device sent hello again (%1): it restarted").arg(peer_firmware()));
    return;
  }
  if (state_ != LinkState::kHandshaking) return;
  next_heartbeat_ms_ = clock_.elapsed() + options_.heartbeat_ms;
  start_threaded_heartbeat();
  set_state(
      LinkState::kConnected,
      QStringLiteral("%1, protocol version %2").arg(peer_firmware()).arg(hello.protocol_version));
  emit connected(peer_);
}

void LinkClient::on_version_mismatch(int peer_version) {
  if (state_ == LinkState::kRefused) return;
  const QString message =
      QStringLiteral(
          "the device speaks protocol version %1, this studio speaks version %2: "
          "update the firmware or the studio so that both match")
          .arg(peer_version)
          .arg(p::kProtocolVersion);
  detach_device();
  fail_all(message);
  set_state(LinkState::kRefused, message);
}

void LinkClient::on_device_frame(quint16 sequence) {
  tx_->last_device_sequence.store(sequence, std::memory_order_relaxed);
}

void LinkClient::on_ack(quint16 sequence) {
  if (emergency_sequence_ && *emergency_sequence_ == sequence) {
    emergency_sequence_.reset();
    pending_.remove(sequence);
    const QString message =
        QStringLiteral("EMERGENCY STOP confirmed by the device (seq %1)").arg(sequence);
    emit logMessage(message);
    emit emergencyStopFinished(true, message);
    return;
  }
  const auto it = pending_.find(sequence);
  if (it == pending_.end()) return;  // late, or the answer to a heartbeat's neighbour
  finish_command(sequence, true, QStringLiteral("%1: acknowledged").arg(it->what));
}

void LinkClient::on_nack(quint16 sequence, p::NackReason reason) {
  if (emergency_sequence_ && *emergency_sequence_ == sequence) {
    emergency_sequence_.reset();
    pending_.remove(sequence);
    const QString message =
        QStringLiteral("EMERGENCY STOP refused by the device: %1: cut its power")
            .arg(describe_nack_reason(reason));
    emit logMessage(message);
    emit emergencyStopFinished(false, message);
    return;
  }
  const auto it = pending_.find(sequence);
  if (it == pending_.end()) return;
  finish_command(
      sequence, false,
      QStringLiteral("%1 refused by the device: %2").arg(it->what, describe_nack_reason(reason)));
}

bool LinkClient::caught_up_since_deadline(std::optional<std::uint64_t>* mark) const {
  const std::uint64_t decoded = reader_.counters().bytes;
  if (!*mark) {
    const QIODevice* device = device_.data();
    const qint64 backlog = device != nullptr ? device->bytesAvailable() : 0;
    *mark = decoded + static_cast<std::uint64_t>(backlog > 0 ? backlog : 0);
  }
  return decoded >= **mark;
}

void LinkClient::on_tick() {
  const qint64 now = clock_.elapsed();
  if (state_ == LinkState::kHandshaking && now >= handshake_deadline_ms_ &&
      caught_up_since_deadline(&handshake_received_by_deadline_)) {
    if (hellos_sent_ < options_.handshake_attempts) {
      send_hello();
    } else {
      const LinkCounters& c = reader_.counters();
      QString why = QStringLiteral("no hello from the device after %1 attempts of %2 ms")
                        .arg(hellos_sent_)
                        .arg(options_.handshake_timeout_ms);
      if (c.bytes == 0) {
        why +=
            QStringLiteral(": nothing received (is the gripper powered and its firmware running?)");
      } else if (c.decoder.frames == 0) {
        why += QStringLiteral(
                   ": %1 bytes received but no valid frame (%2 refused): wrong baud rate, "
                   "or not a ropegrip device")
                   .arg(c.bytes)
                   .arg(c.refused());
      } else {
        why += QStringLiteral(": %1 frames received but no hello").arg(c.decoder.frames);
      }
      detach_device();
      fail_all(why);
      set_state(LinkState::kRefused, why);
      return;
    }
  }
  // Timeouts (copy the keys: finishing one may send the next table frame).
  const QList<quint16> sequences = pending_.keys();
  for (quint16 seq : sequences) {
    const auto it = pending_.find(seq);
    if (it == pending_.end() || now < it->deadline_ms) continue;
    if (!caught_up_since_deadline(&it->received_by_deadline)) continue;
    if (emergency_sequence_ && *emergency_sequence_ == seq) {
      pending_.erase(it);
      if (emergency_sent_ < options_.emergency_retries && device_) {
        emergency_stop();
      } else {
        emergency_sequence_.reset();
        const QString message =
            QStringLiteral(
                "EMERGENCY STOP not confirmed after %1 attempts: cut the gripper's power")
                .arg(emergency_sent_);
        emit logMessage(message);
        emit emergencyStopFinished(false, message);
      }
      continue;
    }
    const int timeout =
        it->kind == CommandKind::kTableChunk || it->kind == CommandKind::kTableCommit
            ? options_.table_timeout_ms
            : options_.command_timeout_ms;
    finish_command(
        seq, false,
        QStringLiteral("%1: no answer from the device within %2 ms").arg(it->what).arg(timeout));
    if (!device_) return;
  }
  if (state_ != LinkState::kConnected || options_.heartbeat_ms <= 0) return;
  if (threaded_) {
    renew_heartbeat_lease();  // the transport's thread beats
  } else if (now >= next_heartbeat_ms_) {
    next_heartbeat_ms_ = now + options_.heartbeat_ms;
    if (send(heartbeat_of(*tx_))) ++tx_->heartbeats;
  }
}

}  // namespace ropegrip::studio::link
