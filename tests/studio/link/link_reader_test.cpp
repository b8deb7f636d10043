// The receive path from a QBuffer: recorded frames come out as typed
// signals; garbage, bit flips, a wrong version, device → host types from the
// wrong side and bad values are counted and refused, the frames around them
// still decode; a disconnect mid-frame is reported and delivers nothing half.
#include "ropegrip/studio/link/link_reader.hpp"

#include <gtest/gtest.h>

#include <QtCore/QBuffer>
#include <QtCore/QByteArray>
#include <QtCore/QCoreApplication>
#include <QtCore/QElapsedTimer>
#include <QtCore/QRandomGenerator>
#include <QtCore/QTimer>
#include <algorithm>
#include <vector>

#include "../support/fake_device.hpp"

namespace ropegrip::studio::link {
namespace {

namespace p = ropegrip::protocol;
using testing::frame_of;
using testing::synthetic_telemetry;
using testing::synthetic_truth;

struct Capture {
  explicit Capture(LinkReader& reader) {
    QObject::connect(&reader, &LinkReader::helloReceived,
                     [this](const p::Hello& h) { hellos.push_back(h); });
    QObject::connect(&reader, &LinkReader::telemetryReceived,
                     [this](const p::Telemetry& t, quint16 seq) {
                       telemetry.push_back(t);
                       sequences.push_back(seq);
                     });
    QObject::connect(&reader, &LinkReader::plantTruthReceived,
                     [this](const p::PlantTruth& t, quint16) { truths.push_back(t); });
    QObject::connect(&reader, &LinkReader::eventReceived,
                     [this](const p::Event& e, quint16) { events.push_back(e); });
    QObject::connect(&reader, &LinkReader::ackReceived, [this](quint16 s) { acks.push_back(s); });
    QObject::connect(&reader, &LinkReader::nackReceived, [this](quint16 s, p::NackReason r) {
      nacks.push_back({s, r});
    });
    QObject::connect(&reader, &LinkReader::paramValueReceived, [this](quint16 id, float v) {
      params.push_back({id, v});
    });
    QObject::connect(&reader, &LinkReader::frameRefused,
                     [this](p::Status, const QString& m) { refused.push_back(m); });
    QObject::connect(&reader, &LinkReader::versionMismatch,
                     [this](int v) { versions.push_back(v); });
    QObject::connect(&reader, &LinkReader::deviceClosed,
                     [this](const QString& m) { closed.push_back(m); });
  }
  std::vector<p::Hello> hellos;
  std::vector<p::Telemetry> telemetry;
  std::vector<quint16> sequences;
  std::vector<p::PlantTruth> truths;
  std::vector<p::Event> events;
  std::vector<quint16> acks;
  std::vector<std::pair<quint16, p::NackReason>> nacks;
  std::vector<std::pair<quint16, float>> params;
  std::vector<QString> refused;
  std::vector<int> versions;
  std::vector<QString> closed;
};

// A recorded session: hello, 50 telemetry + plant_truth pairs, an event, an
// ack, a nack and a parameter value, sequence numbers 0, 1, 2, ...
QByteArray recorded_session(std::vector<p::Telemetry>* sent = nullptr) {
  QByteArray bytes;
  std::uint16_t seq = 0;
  bytes += frame_of(testing::device_hello(), seq++);
  for (int k = 90; k < 140; ++k) {
    const p::Telemetry t = synthetic_telemetry(k);
    if (sent) sent->push_back(t);
    bytes += frame_of(t, seq++);
    bytes += frame_of(synthetic_truth(t), seq++);
  }
  p::Event e;
  e.kind = p::EventKind::kContact;
  e.finger = 1;
  e.time_us = 110000;
  bytes += frame_of(e, seq++);
  p::Ack a;
  a.acked_sequence = 7;
  bytes += frame_of(a, seq++);
  p::Nack n;
  n.nacked_sequence = 8;
  n.reason = p::NackReason::kWrongState;
  bytes += frame_of(n, seq++);
  p::ParamValue v;
  v.param_id = 3;
  v.value = 1.5f;
  bytes += frame_of(v, seq++);
  return bytes;
}

// attach() reads a recording within the reader's time budget (10 ms) and
// leaves the rest to the event loop: on a loaded machine, or under the
// sanitizers, that is before the end. Until the buffer is read (or 10 s).
void read_all(QBuffer* buffer) {
  QElapsedTimer waited;
  waited.start();
  while (buffer->bytesAvailable() > 0 && waited.elapsed() < 10000)
    QCoreApplication::processEvents();
}

TEST(LinkReader, DecodesRecordedFramesFromABuffer) {
  testing::ensure_core_app();
  std::vector<p::Telemetry> sent;
  QByteArray bytes = recorded_session(&sent);
  QBuffer buffer(&bytes);
  ASSERT_TRUE(buffer.open(QIODevice::ReadOnly));
  LinkReader reader;
  Capture got(reader);
  reader.attach(&buffer);  // reads what is there
  read_all(&buffer);

  ASSERT_EQ(got.hellos.size(), 1u);
  EXPECT_STREQ(got.hellos[0].firmware_version.data(), "ropegrip-0.1.0");
  ASSERT_EQ(got.telemetry.size(), sent.size());
  for (std::size_t k = 0; k < sent.size(); ++k) {
    EXPECT_EQ(got.telemetry[k].time_us, sent[k].time_us);
    EXPECT_EQ(got.telemetry[k].state, sent[k].state);
    EXPECT_EQ(got.telemetry[k].microsteps, sent[k].microsteps);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(got.telemetry[k].fingers[i].force_n, sent[k].fingers[i].force_n);
      EXPECT_EQ(got.telemetry[k].fingers[i].node, sent[k].fingers[i].node);
    }
    EXPECT_EQ(got.sequences[k], 1 + 2 * k);
  }
  ASSERT_EQ(got.truths.size(), sent.size());
  EXPECT_EQ(got.truths[20].fingers[2].reference_force_n,
            synthetic_truth(sent[20]).fingers[2].reference_force_n);
  ASSERT_EQ(got.events.size(), 1u);
  EXPECT_EQ(got.events[0].finger, 1);
  ASSERT_EQ(got.acks.size(), 1u);
  EXPECT_EQ(got.acks[0], 7);
  ASSERT_EQ(got.nacks.size(), 1u);
  EXPECT_EQ(got.nacks[0].second, p::NackReason::kWrongState);
  ASSERT_EQ(got.params.size(), 1u);
  EXPECT_EQ(got.params[0].second, 1.5f);
  EXPECT_TRUE(got.refused.empty());

  const LinkCounters& c = reader.counters();
  EXPECT_EQ(c.bytes, static_cast<std::uint64_t>(bytes.size()));
  EXPECT_EQ(c.telemetry_frames, sent.size());
  EXPECT_EQ(c.decoder.frames, 1 + 2 * sent.size() + 4);
  EXPECT_EQ(c.refused(), 0u);
  EXPECT_EQ(c.decoder.dropped_frames, 0u);
}

// Like the studio's threaded serial port under a stream faster than the UI
// thread decodes: every read finds another frame behind it, for `frames`.
class FloodingDevice : public QIODevice {
 public:
  explicit FloodingDevice(int frames) : left_(frames) {
    open(QIODevice::ReadOnly | QIODevice::Unbuffered);
    refill();
  }
  bool isSequential() const override { return true; }
  qint64 bytesAvailable() const override { return incoming_.size() + QIODevice::bytesAvailable(); }
  bool flooding() const { return left_ > 0; }

 protected:
  qint64 readData(char* data, qint64 max) override {
    const qint64 n = std::min<qint64>(max, incoming_.size());
    std::copy(incoming_.constData(), incoming_.constData() + n, data);
    incoming_.remove(0, static_cast<qsizetype>(n));
    refill();
    return n;
  }
  qint64 writeData(const char*, qint64) override { return -1; }

 private:
  void refill() {
    if (left_ <= 0) return;
    incoming_.append(frame_of(synthetic_telemetry(sequence_), sequence_));
    ++sequence_;
    --left_;
  }
  QByteArray incoming_;
  int left_;
  quint16 sequence_ = 0;
};

TEST(LinkReader, LetsTheEventLoopRunWhileTheStreamOutrunsIt) {
  // The heartbeat and the command timeouts are timers on the reader's
  // thread: a read that drained a stream that never runs dry starved them
  // (the firmware then faulted: heartbeat lost).
  testing::ensure_core_app();
  constexpr int kFrames = 2000;
  FloodingDevice device(kFrames);
  LinkReader reader;
  reader.set_read_budget_ms(0);  // one read per pass of the event loop
  Capture got(reader);
  std::size_t decoded_when_timer_fired = 0;
  bool fired = false;
  QTimer::singleShot(0, [&] {
    fired = true;
    decoded_when_timer_fired = got.telemetry.size();
  });
  reader.attach(&device);
  QElapsedTimer waited;
  waited.start();
  while ((device.flooding() || device.bytesAvailable() > 0) && waited.elapsed() < 20000)
    QCoreApplication::processEvents();
  ASSERT_TRUE(fired);
  EXPECT_LT(decoded_when_timer_fired, static_cast<std::size_t>(kFrames / 2));
  // Nothing lost by reading in slices.
  ASSERT_EQ(got.telemetry.size(), static_cast<std::size_t>(kFrames));
  EXPECT_EQ(reader.counters().decoder.dropped_frames, 0u);
  EXPECT_EQ(reader.counters().refused(), 0u);
}

TEST(LinkReader, CountsGarbageAndKeepsEveryIntactFrame) {
  testing::ensure_core_app();
  QRandomGenerator random(7);
  QByteArray bytes;
  std::uint16_t seq = 0;
  int intact = 0;
  for (int k = 0; k < 300; ++k) {
    QByteArray frame = frame_of(synthetic_telemetry(k), seq++);
    if (k % 5 == 1) {
      // One flipped bit inside the frame (never a delimiter: 0x00 → nonzero
      // would merge frames, which is also refused but not counted once).
      const int at = 1 + static_cast<int>(random.bounded(frame.size() - 2));
      frame[at] = static_cast<char>(frame[at] ^ (1 << random.bounded(8)));
    } else {
      ++intact;
    }
    bytes += frame;
    if (k % 7 == 3) {  // line noise between frames
      QByteArray noise(static_cast<qsizetype>(random.bounded(1, 60)), '\0');
      for (char& b : noise) b = static_cast<char>(random.bounded(256));
      bytes += noise;
    }
  }
  QBuffer buffer(&bytes);
  ASSERT_TRUE(buffer.open(QIODevice::ReadOnly));
  LinkReader reader;
  Capture got(reader);
  reader.attach(&buffer);
  read_all(&buffer);

  EXPECT_EQ(static_cast<int>(got.telemetry.size()), intact);
  const LinkCounters& c = reader.counters();
  EXPECT_GT(c.decoder.errors(), 0u);
  EXPECT_EQ(got.refused.size(), c.refused());
  // Every telemetry that came out is one that was sent, unchanged.
  for (std::size_t k = 0; k < got.telemetry.size(); ++k) {
    const p::Telemetry expected = synthetic_telemetry(static_cast<int>(got.sequences[k]));
    EXPECT_EQ(got.telemetry[k].time_us, expected.time_us);
    EXPECT_EQ(got.telemetry[k].fingers[1].force_n, expected.fingers[1].force_n);
  }
  // The corrupted frames are the sequence gaps.
  EXPECT_EQ(c.decoder.dropped_frames, static_cast<std::uint32_t>(300 - intact));
}

TEST(LinkReader, ReportsADisconnectMidFrameAndDeliversNothingHalf) {
  testing::ensure_core_app();
  testing::FakeDevice device;
  LinkReader reader;
  Capture got(reader);
  reader.attach(&device);
  const QByteArray whole = frame_of(synthetic_telemetry(120), 0);
  device.inject(whole);
  device.inject(frame_of(synthetic_telemetry(121), 1).left(30));  // cut by the disconnect
  device.end();
  EXPECT_EQ(got.telemetry.size(), 1u);
  ASSERT_EQ(got.closed.size(), 1u);
  EXPECT_TRUE(got.closed[0].contains(QStringLiteral("ended the link")));
  // Reattached (reconnect): the half frame is dropped, the next frame is whole.
  reader.attach(&device);
  device.inject(frame_of(synthetic_telemetry(122), 2).mid(1));  // no leading delimiter
  EXPECT_EQ(got.telemetry.size(), 2u);
  EXPECT_EQ(got.telemetry[1].time_us, synthetic_telemetry(122).time_us);
  EXPECT_EQ(reader.counters().decoder.errors(), 0u);
}

TEST(LinkReader, JoiningAStreamMidFrameRefusesNothing) {
  // The board (or the SIL) writes from boot: the port may open mid-frame.
  testing::ensure_core_app();
  testing::FakeDevice device;
  LinkReader reader;
  Capture got(reader);
  reader.attach(&device);
  device.inject(frame_of(synthetic_telemetry(40), 0).mid(9));
  device.inject(frame_of(synthetic_telemetry(41), 1));
  ASSERT_EQ(got.telemetry.size(), 1u);
  EXPECT_EQ(got.telemetry[0].time_us, synthetic_telemetry(41).time_us);
  EXPECT_EQ(reader.counters().refused(), 0u);
  EXPECT_GT(reader.counters().decoder.bytes_before_sync, 0u);
  // Once in step, the same cut frame is refused and counted.
  device.inject(frame_of(synthetic_telemetry(42), 2).mid(9));
  device.inject(frame_of(synthetic_telemetry(43), 3));
  EXPECT_EQ(got.telemetry.size(), 2u);
  EXPECT_EQ(reader.counters().refused(), 1u);
}

TEST(LinkReader, ReportsClosingTheBufferAsADisconnect) {
  testing::ensure_core_app();
  QByteArray bytes = frame_of(synthetic_telemetry(5), 0);
  QBuffer buffer(&bytes);
  ASSERT_TRUE(buffer.open(QIODevice::ReadOnly));
  LinkReader reader;
  Capture got(reader);
  reader.attach(&buffer);
  buffer.close();
  ASSERT_EQ(got.closed.size(), 1u);
  EXPECT_EQ(got.telemetry.size(), 1u);
}

TEST(LinkReader, NamesAnotherProtocolVersion) {
  testing::ensure_core_app();
  testing::FakeDevice device;
  LinkReader reader;
  Capture got(reader);
  reader.attach(&device);
  device.inject(testing::raw_frame(2, 0x01, 0, testing::body_of(testing::device_hello())));
  ASSERT_EQ(got.versions.size(), 1u);
  EXPECT_EQ(got.versions[0], 2);
  EXPECT_EQ(got.hellos.size(), 0u);
  EXPECT_EQ(reader.counters().decoder.bad_version, 1u);
}

TEST(LinkReader, RefusesBadValuesAndHostMessagesFromTheDevice) {
  testing::ensure_core_app();
  testing::FakeDevice device;
  LinkReader reader;
  Capture got(reader);
  reader.attach(&device);
  QByteArray body = testing::body_of(synthetic_telemetry(150));
  body[4] = 9;  // state 9 does not exist
  device.inject(testing::raw_frame(1, 0x10, 0, body));
  device.inject(frame_of(p::StartGrasp{}, 1));
  device.inject(frame_of(synthetic_telemetry(151), 2));
  EXPECT_EQ(got.telemetry.size(), 1u);
  ASSERT_EQ(got.refused.size(), 2u);
  EXPECT_EQ(got.refused[0], QStringLiteral("telemetry (seq 0): bad value"));
  EXPECT_EQ(got.refused[1], QStringLiteral("start_grasp (seq 1): not a device → host message"));
  EXPECT_EQ(reader.counters().bad_messages, 1u);
  EXPECT_EQ(reader.counters().unexpected, 1u);
}

TEST(LinkReader, CountsSequenceGapsAsDroppedFrames) {
  testing::ensure_core_app();
  LinkReader reader;
  Capture got(reader);
  QByteArray bytes;
  for (std::uint16_t seq : {10, 11, 12, 15, 16, 20})
    bytes += frame_of(synthetic_telemetry(seq), seq);
  reader.feed(bytes.constData(), bytes.size());
  EXPECT_EQ(got.telemetry.size(), 6u);
  EXPECT_EQ(reader.counters().decoder.sequence_gaps, 2u);
  EXPECT_EQ(reader.counters().decoder.dropped_frames, 5u);
  reader.reset_counters();
  EXPECT_EQ(reader.counters().decoder.dropped_frames, 0u);
  EXPECT_EQ(reader.counters().bytes, 0u);
}

TEST(LinkReader, SurvivesAMegabyteOfRandomBytes) {
  testing::ensure_core_app();
  QRandomGenerator random(11);
  QByteArray bytes(1 << 20, '\0');
  for (char& b : bytes) b = static_cast<char>(random.bounded(256));
  bytes += frame_of(synthetic_telemetry(3), 0);
  LinkReader reader;
  Capture got(reader);
  reader.feed(bytes.constData(), bytes.size());
  ASSERT_GE(got.telemetry.size(), 1u);
  EXPECT_EQ(got.telemetry.back().time_us, synthetic_telemetry(3).time_us);
  EXPECT_GT(reader.counters().decoder.errors(), 100u);
}

}  // namespace
}  // namespace ropegrip::studio::link
