// The command side against a scripted gripper on an in-memory device: the
// handshake and its refusals, acks/nacks/timeouts by sequence number, the
// table upload chunk by chunk, the heartbeat, the emergency stop and a device
// that vanishes.
#include "ropegrip/studio/link/link_client.hpp"

#include <gtest/gtest.h>

#include <QtCore/QByteArray>
#include <QtTest/QSignalSpy>
#include <QtTest/QTest>
#include <cstring>
#include <vector>

#include "../support/fake_device.hpp"
#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace ropegrip::studio::link {
namespace {

namespace p = ropegrip::protocol;
using testing::FakeDevice;
using testing::FakeGripper;
using testing::frame_of;

LinkOptions fast_options() {
  LinkOptions o;
  o.handshake_timeout_ms = 60;
  o.handshake_attempts = 2;
  o.command_timeout_ms = 80;
  o.table_timeout_ms = 80;
  o.heartbeat_ms = 50;
  return o;
}

// Answers hello with hello; everything else with ack unless `reply` says otherwise.
struct Rig {
  Rig() {
    testing::ensure_core_app();
    gripper.answer = [this](const p::Frame& f) {
      if (f.header.type == p::MessageType::kHello) {
        if (answer_hello) gripper.send(hello);
        return;
      }
      if (f.header.type == p::MessageType::kAck) return;  // heartbeats
      if (reply) {
        reply(f);
      } else {
        gripper.ack(f.header.sequence);
      }
    };
  }
  void connect_link() {
    client.open_link(&device);
    ASSERT_EQ(client.state(), LinkState::kConnected) << client.state_message().toStdString();
  }
  FakeDevice device;
  FakeGripper gripper{device};
  LinkClient client{fast_options()};
  p::Hello hello = testing::device_hello();
  bool answer_hello = true;
  std::function<void(const p::Frame&)> reply;
};

TEST(LinkClient, HandshakeReportsTheFirmwareAndProtocolVersion) {
  Rig rig;
  QSignalSpy states(&rig.client, &LinkClient::stateChanged);
  rig.connect_link();
  EXPECT_EQ(rig.client.peer_firmware(), QStringLiteral("ropegrip-0.1.0"));
  EXPECT_EQ(rig.client.state_message(), QStringLiteral("ropegrip-0.1.0, protocol version 1"));
  ASSERT_EQ(rig.gripper.received.size(), 1u);
  EXPECT_EQ(rig.gripper.received[0].header.type, p::MessageType::kHello);
  EXPECT_EQ(states.count(), 2);  // handshaking, connected
}

TEST(LinkClient, RefusesAPeerOfAnotherProtocolVersion) {
  Rig rig;
  rig.hello.protocol_version = 2;  // body says 2, header says 1
  rig.client.open_link(&rig.device);
  EXPECT_EQ(rig.client.state(), LinkState::kRefused);
  EXPECT_TRUE(rig.client.state_message().contains(
      QStringLiteral("the device speaks protocol version 2, this studio speaks version 1")))
      << rig.client.state_message().toStdString();
  EXPECT_FALSE(rig.client.stop().has_value());
  EXPECT_TRUE(rig.client.last_error().contains(QStringLiteral("not connected")));
}

TEST(LinkClient, RefusesFramesOfAnotherProtocolVersion) {
  Rig rig;
  rig.answer_hello = false;
  rig.client.open_link(&rig.device);
  rig.device.inject(testing::raw_frame(3, 0x01, 0, testing::body_of(testing::device_hello())));
  EXPECT_EQ(rig.client.state(), LinkState::kRefused);
  EXPECT_TRUE(rig.client.state_message().contains(QStringLiteral("protocol version 3")));
}

TEST(LinkClient, LogsRefusedFramesAFewInFullThenEveryHundredth) {
  Rig rig;
  rig.connect_link();
  QSignalSpy log(&rig.client, &LinkClient::logMessage);
  // 0x00, a code byte promising 5 bytes, one byte, 0x00: a frame cut mid-block.
  const QByteArray cut = QByteArray::fromHex("00050100");
  for (int i = 0; i < 250; ++i) rig.device.inject(cut);
  EXPECT_EQ(rig.client.reader().counters().refused(), 250u);
  std::vector<QString> refusals;
  for (const QList<QVariant>& args : log) {
    const QString line = args.at(0).toString();
    if (line.contains(QStringLiteral("refused"))) refusals.push_back(line);
  }
  ASSERT_EQ(refusals.size(), 12u);  // 1 … 10, 100, 200
  EXPECT_TRUE(refusals[0].contains(QStringLiteral("bad COBS"))) << refusals[0].toStdString();
  EXPECT_TRUE(refusals[0].contains(QStringLiteral("refusal 1 of this connection")));
  EXPECT_TRUE(refusals[11].contains(QStringLiteral("refusal 200 of")));
}

TEST(LinkClient, GivesUpTheHandshakeWithAReason) {
  Rig rig;
  rig.answer_hello = false;
  rig.client.open_link(&rig.device);
  EXPECT_EQ(rig.client.state(), LinkState::kHandshaking);
  ASSERT_TRUE(QTest::qWaitFor([&] { return rig.client.state() != LinkState::kHandshaking; }, 2000));
  EXPECT_EQ(rig.client.state(), LinkState::kRefused);
  EXPECT_TRUE(rig.client.state_message().contains(QStringLiteral("nothing received")))
      << rig.client.state_message().toStdString();
  EXPECT_EQ(rig.gripper.count(p::MessageType::kHello), 2);

  // Line noise instead (wrong baud rate): named as such.
  Rig noisy;
  noisy.answer_hello = false;
  noisy.client.open_link(&noisy.device);
  noisy.device.inject(QByteArray("\x13\x77\x00\x52\x99\x00", 6));
  ASSERT_TRUE(
      QTest::qWaitFor([&] { return noisy.client.state() != LinkState::kHandshaking; }, 2000));
  EXPECT_TRUE(noisy.client.state_message().contains(QStringLiteral("wrong baud rate")))
      << noisy.client.state_message().toStdString();
}

TEST(LinkClient, TracksAcksNacksAndTimeoutsBySequence) {
  Rig rig;
  rig.connect_link();
  std::vector<std::tuple<quint16, CommandKind, bool, QString>> done;
  QObject::connect(
      &rig.client, &LinkClient::commandFinished,
      [&](quint16 s, CommandKind k, bool ok, const QString& m) { done.emplace_back(s, k, ok, m); });
  std::vector<p::Frame> held;
  std::vector<QByteArray> bodies;
  rig.reply = [&](const p::Frame& f) {
    if (f.header.type == p::MessageType::kStartGrasp) {
      p::StartGrasp g;
      ASSERT_EQ(p::decode_message(f, &g), p::Status::kOk);
      EXPECT_EQ(g.mode, bodies.empty() ? p::GraspMode::kToForceLimit : p::GraspMode::kToStepTarget);
      bodies.emplace_back(reinterpret_cast<const char*>(f.body), f.header.body_length);
      rig.gripper.ack(f.header.sequence);
    } else if (f.header.type == p::MessageType::kOpen) {
      rig.gripper.nack(f.header.sequence, p::NackReason::kWrongState);
    } else if (f.header.type == p::MessageType::kGetParam) {
      // no answer: times out
    } else if (f.header.type == p::MessageType::kSetParam) {
      p::ParamValue v;
      v.param_id = 4;
      v.value = 2.5f;
      rig.gripper.send(v);
      rig.gripper.ack(f.header.sequence);
    } else {
      rig.gripper.ack(f.header.sequence);
    }
  };
  QSignalSpy params(&rig.client.reader(), &LinkReader::paramValueReceived);
  const auto a = rig.client.start_grasp_to_force(10.0f, 5.0f);
  const auto b = rig.client.start_grasp_to_steps(12800, 4.0f);
  const auto c = rig.client.open_gripper();
  const auto d = rig.client.get_param(99);
  const auto e = rig.client.set_param(4, 2.5f);
  const auto f = rig.client.clear_fault();
  ASSERT_TRUE(a && b && c && d && e && f);
  EXPECT_EQ(*b, *a + 1);
  ASSERT_TRUE(QTest::qWaitFor([&] { return rig.client.pending_commands() == 0; }, 2000));
  ASSERT_EQ(done.size(), 6u);
  auto find = [&](quint16 seq) {
    for (const auto& t : done)
      if (std::get<0>(t) == seq) return t;
    ADD_FAILURE() << "no result for seq " << seq;
    return done.front();
  };
  EXPECT_TRUE(std::get<2>(find(*a)));
  EXPECT_EQ(std::get<1>(find(*a)), CommandKind::kStartGrasp);
  EXPECT_TRUE(std::get<2>(find(*b)));
  EXPECT_FALSE(std::get<2>(find(*c)));
  EXPECT_EQ(std::get<3>(find(*c)),
            QStringLiteral("open (seq %1) refused by the device: not allowed in the current state")
                .arg(*c));
  EXPECT_FALSE(std::get<2>(find(*d)));
  EXPECT_EQ(std::get<3>(find(*d)),
            QStringLiteral("get_param (seq %1): no answer from the device within 80 ms").arg(*d));
  EXPECT_TRUE(std::get<2>(find(*e)));
  EXPECT_TRUE(std::get<2>(find(*f)));
  EXPECT_EQ(params.count(), 1);
  // Refused before sending: the protocol's and the client's own checks.
  EXPECT_FALSE(rig.client.start_grasp_to_force(-1.0f, 5.0f));
  EXPECT_TRUE(rig.client.last_error().contains(QStringLiteral("force limit = -1 N")));
  EXPECT_FALSE(rig.client.start_grasp_to_steps(100, std::numeric_limits<float>::infinity()));
  EXPECT_TRUE(rig.client.last_error().contains(QStringLiteral("a value the protocol refuses")));
}

TEST(LinkClient, SendsAHeartbeatWhileConnected) {
  Rig rig;
  rig.connect_link();
  QTest::qWait(300);
  EXPECT_GE(rig.gripper.count(p::MessageType::kAck), 3);
}

TEST(LinkClient, RefusesAHeartbeatTimeoutTheStudiosOwnBeatWouldTrip) {
  // fast_options() beats every 50 ms: a firmware timeout under 100 ms would
  // fault the gripper between two beats. 0 (off) and 100 ms and up go out.
  Rig rig;
  rig.connect_link();
  const quint16 heartbeat_timeout = 5;  // docs/protocol.md, parameters
  EXPECT_FALSE(rig.client.set_param(heartbeat_timeout, 60.0f).has_value());
  EXPECT_EQ(rig.client.last_error(),
            QStringLiteral("set_param: heartbeat_timeout_ms = 60 ms is below 100 ms, twice this "
                           "studio's heartbeat (50 ms): the gripper would fault between beats "
                           "(0 turns the supervision off)"));
  const int sent = rig.gripper.count(p::MessageType::kSetParam);
  EXPECT_EQ(sent, 0);
  EXPECT_TRUE(rig.client.set_param(heartbeat_timeout, 0.0f).has_value());
  EXPECT_TRUE(rig.client.set_param(heartbeat_timeout, 100.0f).has_value());
  EXPECT_TRUE(rig.client.set_param(4, 60.0f).has_value());  // another parameter: as it is
  EXPECT_EQ(rig.gripper.count(p::MessageType::kSetParam), 3);
}

TEST(LinkClient, AnAnswerTheReaderHasNotDecodedYetIsNoTimeout) {
  // On a loaded machine the reader decodes behind the stream: an ack that
  // arrived before the deadline but sits in the port's backlog must be read
  // before the command is called unanswered (an emergency stop reported as
  // unconfirmed would tell the user to cut the power for nothing).
  Rig rig;
  rig.connect_link();
  rig.reply = [&](const p::Frame& f) {
    rig.device.inject_quietly(frame_of(p::Ack{f.header.sequence}, 100));
  };
  QSignalSpy done(&rig.client, &LinkClient::commandFinished);
  ASSERT_TRUE(rig.client.stop().has_value());
  QTest::qWait(3 * fast_options().command_timeout_ms);  // the deadline passes, unread
  EXPECT_EQ(done.count(), 0) << "timed out with the answer in the backlog";
  rig.device.announce();
  QTest::qWait(2 * 20);
  ASSERT_EQ(done.count(), 1);
  EXPECT_TRUE(done.at(0).at(2).toBool()) << done.at(0).at(3).toString().toStdString();
  // Nothing in the backlog: the timeout comes as before.
  rig.reply = [](const p::Frame&) {};
  ASSERT_TRUE(rig.client.stop().has_value());
  QTest::qWait(3 * fast_options().command_timeout_ms);
  ASSERT_EQ(done.count(), 2);
  EXPECT_FALSE(done.at(1).at(2).toBool());
}

// A FakeDevice that is a ThreadedTransport: the test plays its thread and
// calls the beat itself.
class FakeThreadedDevice : public FakeDevice, public ThreadedTransport {
 public:
  bool queue_bytes(const char* data, qint64 size) override { return write(data, size) == size; }
  void start_heartbeat(std::function<void()> beat, int interval_ms) override {
    beat_ = std::move(beat);
    interval_ms_ = interval_ms;
  }
  void stop_heartbeat() override {
    beat_ = nullptr;
    ++stops;
  }
  bool beating() const { return static_cast<bool>(beat_); }
  void beat() {
    if (beat_) beat_();
  }
  int interval_ms() const { return interval_ms_; }
  int stops = 0;

 private:
  std::function<void()> beat_;
  int interval_ms_ = 0;
};

TEST(LinkClient, OnAThreadedTransportTheTransportBeatsWhileTheLeaseHolds) {
  testing::ensure_core_app();
  FakeThreadedDevice device;
  FakeGripper gripper(device);
  gripper.answer = [&](const p::Frame& f) {
    if (f.header.type == p::MessageType::kHello) gripper.send(testing::device_hello());
    if (f.header.type == p::MessageType::kStop) gripper.ack(f.header.sequence);
  };
  LinkOptions o = fast_options();
  o.heartbeat_lease_ms = 150;
  LinkClient client(o);
  client.open_link(&device);
  ASSERT_EQ(client.state(), LinkState::kConnected);
  ASSERT_TRUE(device.beating());
  EXPECT_EQ(device.interval_ms(), o.heartbeat_ms);

  // The client's own thread sends no heartbeat of its own now.
  QTest::qWait(200);
  EXPECT_EQ(gripper.count(p::MessageType::kAck), 0);
  // The transport's beats and the client's commands share one sequence.
  gripper.send(testing::synthetic_telemetry(7));  // the device's frame 1
  QCoreApplication::processEvents();
  device.beat();
  const auto stop = client.stop();
  ASSERT_TRUE(stop.has_value());
  device.beat();
  ASSERT_EQ(gripper.received.size(), 4u);  // hello, ack, stop, ack
  for (std::size_t k = 1; k < gripper.received.size(); ++k)
    EXPECT_EQ(gripper.received[k].header.sequence,
              static_cast<quint16>(gripper.received[k - 1].header.sequence + 1))
        << k;
  EXPECT_EQ(gripper.received[1].header.type, p::MessageType::kAck);
  EXPECT_EQ(gripper.received[2].header.sequence, *stop);
  p::Ack beat;
  ASSERT_EQ(p::decode_body(reinterpret_cast<const std::uint8_t*>(gripper.received[1].body.data()),
                           static_cast<std::size_t>(gripper.received[1].body.size()), &beat),
            p::Status::kOk);
  EXPECT_EQ(beat.acked_sequence, 1u);  // the device's last frame
  EXPECT_EQ(client.heartbeats_sent(), 2u);

  // The client's thread stops ticking (hangs) past the lease: no more beats,
  // so the firmware's supervision can stop the gripper.
  QTest::qSleep(o.heartbeat_lease_ms + 100);
  device.beat();
  EXPECT_EQ(gripper.received.size(), 4u);
  // It ticks again: the lease is renewed.
  QTest::qWait(3 * 20);
  device.beat();
  EXPECT_EQ(gripper.received.size(), 5u);

  client.close_link();
  EXPECT_FALSE(device.beating());
  EXPECT_EQ(device.stops, 1);
}

QByteArray paper_blob() {
  static const QByteArray blob = [] {
    sensing::TableOptions o;
    o.columns = 10;
    o.levels = 12;
    o.elements_per_segment = 2;
    const std::vector<std::uint8_t> b =
        sensing::tables_blob(sensing::build_sensing_tables(model::load_preset("paper"), o));
    return QByteArray(reinterpret_cast<const char*>(b.data()), static_cast<qsizetype>(b.size()));
  }();
  return blob;
}

TEST(LinkClient, UploadsTablesChunkByChunkWaitingForEachAck) {
  Rig rig;
  rig.connect_link();
  const QByteArray blob = paper_blob();
  QByteArray assembled;
  int in_flight = 0, max_in_flight = 0;
  std::vector<quint16> unanswered;
  rig.reply = [&](const p::Frame& f) {
    ++in_flight;
    max_in_flight = std::max(max_in_flight, in_flight);
    if (f.header.type == p::MessageType::kTableChunk) {
      p::TableChunk c;
      ASSERT_EQ(p::decode_message(f, &c), p::Status::kOk);
      EXPECT_EQ(c.offset, static_cast<std::uint32_t>(assembled.size()));
      EXPECT_EQ(c.total_bytes, static_cast<std::uint32_t>(blob.size()));
      assembled.append(reinterpret_cast<const char*>(c.data.data()), c.data_bytes);
    } else if (f.header.type == p::MessageType::kTableCommit) {
      p::TableCommit c;
      ASSERT_EQ(p::decode_message(f, &c), p::Status::kOk);
      EXPECT_EQ(c.crc32, sensing::crc32(reinterpret_cast<const std::uint8_t*>(blob.constData()),
                                        static_cast<std::size_t>(blob.size())));
    }
    unanswered.push_back(f.header.sequence);
  };
  QSignalSpy progress(&rig.client, &LinkClient::tableUploadProgress);
  QSignalSpy finished(&rig.client, &LinkClient::tableUploadFinished);
  QString error;
  ASSERT_TRUE(rig.client.upload_tables(blob, &error)) << error.toStdString();
  EXPECT_TRUE(rig.client.uploading());
  EXPECT_FALSE(rig.client.start_grasp_to_force(5.0f, 5.0f));  // not during an upload
  // The device answers later, one frame at a time (from the event loop).
  while (finished.isEmpty()) {
    ASSERT_TRUE(QTest::qWaitFor([&] { return !unanswered.empty(); }, 1000));
    const quint16 seq = unanswered.front();
    unanswered.erase(unanswered.begin());
    --in_flight;
    rig.gripper.ack(seq);
  }
  EXPECT_EQ(max_in_flight, 1);
  ASSERT_EQ(finished.count(), 1);
  EXPECT_TRUE(finished.at(0).at(0).toBool()) << finished.at(0).at(1).toString().toStdString();
  EXPECT_EQ(assembled, blob);
  const int chunks = static_cast<int>((blob.size() + 199) / 200);
  EXPECT_EQ(rig.gripper.count(p::MessageType::kTableChunk), chunks);
  EXPECT_EQ(rig.gripper.count(p::MessageType::kTableCommit), 1);
  EXPECT_EQ(progress.last().at(0).toLongLong(), blob.size());
}

TEST(LinkClient, StopsTheUploadAtTheFirstNackOrTimeout) {
  Rig rig;
  rig.connect_link();
  int chunks = 0;
  rig.reply = [&](const p::Frame& f) {
    if (++chunks == 3) {
      rig.gripper.nack(f.header.sequence, p::NackReason::kTableOutOfOrder);
    } else {
      rig.gripper.ack(f.header.sequence);
    }
  };
  QSignalSpy finished(&rig.client, &LinkClient::tableUploadFinished);
  QString error;
  ASSERT_TRUE(rig.client.upload_tables(paper_blob(), &error));
  ASSERT_TRUE(QTest::qWaitFor([&] { return !finished.isEmpty(); }, 2000));
  EXPECT_FALSE(finished.at(0).at(0).toBool());
  EXPECT_TRUE(finished.at(0).at(1).toString().startsWith(
      QStringLiteral("table upload failed at byte 400 of ")))
      << finished.at(0).at(1).toString().toStdString();
  EXPECT_TRUE(finished.at(0).at(1).toString().contains(QStringLiteral("out of order")));
  EXPECT_EQ(chunks, 3);

  Rig silent;
  silent.connect_link();
  silent.reply = [](const p::Frame&) {};
  QSignalSpy timed_out(&silent.client, &LinkClient::tableUploadFinished);
  ASSERT_TRUE(silent.client.upload_tables(paper_blob(), &error));
  ASSERT_TRUE(QTest::qWaitFor([&] { return !timed_out.isEmpty(); }, 2000));
  EXPECT_TRUE(timed_out.at(0).at(1).toString().contains(
      QStringLiteral("table_chunk (seq 1): no answer from the device within 80 ms")))
      << timed_out.at(0).at(1).toString().toStdString();
}

TEST(LinkClient, RefusesABlobThatIsNotSensingTables) {
  Rig rig;
  rig.connect_link();
  QString error;
  EXPECT_FALSE(rig.client.upload_tables(QByteArray("hello, not tables"), &error));
  EXPECT_TRUE(error.contains(QStringLiteral("table blob (17 bytes)"))) << error.toStdString();
  EXPECT_TRUE(error.contains(QStringLiteral("ropegrip tables --blob"))) << error.toStdString();
  QByteArray corrupt = paper_blob();
  corrupt[100] = static_cast<char>(corrupt[100] ^ 0x40);
  EXPECT_FALSE(rig.client.upload_tables(corrupt, &error));
  EXPECT_TRUE(error.contains(QStringLiteral("CRC"), Qt::CaseInsensitive)) << error.toStdString();
  EXPECT_FALSE(rig.client.upload_tables(QByteArray(), &error));
  EXPECT_EQ(error, QStringLiteral("table blob: the file is empty"));
  // A device that does not announce table upload.
  Rig old;
  old.hello = testing::device_hello("ropegrip-0.0.9", p::kCapabilityModelMethod);
  old.connect_link();
  EXPECT_FALSE(old.client.upload_tables(paper_blob(), &error));
  EXPECT_TRUE(error.contains(QStringLiteral("does not announce table upload")))
      << error.toStdString();
}

TEST(LinkClient, EmergencyStopIsConfirmedOrRetriedThenReported) {
  Rig rig;
  rig.connect_link();
  QSignalSpy estop(&rig.client, &LinkClient::emergencyStopFinished);
  rig.client.emergency_stop();
  ASSERT_EQ(estop.count(), 1);  // acked at once by the rig
  EXPECT_TRUE(estop.at(0).at(0).toBool());

  Rig deaf;
  deaf.connect_link();
  deaf.reply = [](const p::Frame&) {};
  QSignalSpy unconfirmed(&deaf.client, &LinkClient::emergencyStopFinished);
  deaf.client.emergency_stop();
  ASSERT_TRUE(QTest::qWaitFor([&] { return !unconfirmed.isEmpty(); }, 2000));
  EXPECT_FALSE(unconfirmed.at(0).at(0).toBool());
  EXPECT_TRUE(
      unconfirmed.at(0).at(1).toString().contains(QStringLiteral("cut the gripper's power")));
  EXPECT_EQ(deaf.gripper.count(p::MessageType::kStop), 3);

  // Without any link it says so at once.
  Rig none;
  QSignalSpy nolink(&none.client, &LinkClient::emergencyStopFinished);
  none.client.emergency_stop();
  ASSERT_EQ(nolink.count(), 1);
  EXPECT_FALSE(nolink.at(0).at(0).toBool());
}

TEST(LinkClient, AVanishingDeviceFailsWhatWasPendingWithAClearState) {
  Rig rig;
  rig.connect_link();
  rig.reply = [](const p::Frame&) {};
  std::vector<QString> failures;
  QObject::connect(&rig.client, &LinkClient::commandFinished,
                   [&](quint16, CommandKind, bool ok, const QString& m) {
                     if (!ok) failures.push_back(m);
                   });
  ASSERT_TRUE(rig.client.stop());
  rig.device.end();
  EXPECT_EQ(rig.client.state(), LinkState::kLost);
  EXPECT_TRUE(rig.client.state_message().contains(QStringLiteral("ended the link")));
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_TRUE(failures[0].startsWith(QStringLiteral("link lost: "))) << failures[0].toStdString();
  EXPECT_FALSE(rig.client.open_gripper());

  // A port that stops taking bytes.
  Rig stuck;
  stuck.connect_link();
  stuck.device.fail_writes(true);
  EXPECT_FALSE(stuck.client.stop());
  EXPECT_EQ(stuck.client.state(), LinkState::kLost);
  EXPECT_TRUE(stuck.client.state_message().contains(QStringLiteral("cannot write to the device")));

  // The app's report (a QSerialPort error) does the same.
  Rig unplugged;
  unplugged.connect_link();
  unplugged.client.device_lost(QStringLiteral("/dev/ttyUSB0 vanished"));
  EXPECT_EQ(unplugged.client.state(), LinkState::kLost);
  EXPECT_EQ(unplugged.client.state_message(), QStringLiteral("/dev/ttyUSB0 vanished"));
}

}  // namespace
}  // namespace ropegrip::studio::link
