// The protocol glue with byte strings: commands in → ack/nack and state
// changes, events and telemetry out, corrupt frames counted and ignored.
#include "ropegrip/firmware/core/core_link.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <vector>

#include "../../sensing/synthetic_tables.hpp"

namespace ropegrip::firmware::core {
namespace {

namespace p = ropegrip::protocol;

class FakeHal : public Hal {
 public:
  virtual ~FakeHal() = default;
  void set_motor_enabled(bool on) override { enabled = on; }
  void command_position(std::int32_t microsteps) override { position = microsteps; }
  void read_adc(std::uint16_t (&codes)[kFingerCount]) override {
    ++reads;
    for (int i = 0; i < kFingerCount; ++i)
      codes[i] = static_cast<std::uint16_t>(code[i] + static_cast<int>(reads % 3));  // dither
  }
  std::uint32_t now_us() override { return time_us; }
  void kick_watchdog() override {}
  bool watchdog_reset_at_boot() override { return false; }
  bool open_limit_active() override { return position <= 0; }
  bool enabled = false;
  std::int32_t position = 0;
  std::uint32_t time_us = 0;
  int code[kFingerCount] = {2000, 2000, 2000};
  unsigned reads = 0;
};

class FakeSerial : public SerialPort {
 public:
  virtual ~FakeSerial() = default;
  bool read_byte(std::uint8_t* out) override {
    if (rx.empty()) return false;
    *out = rx.front();
    rx.pop_front();
    return true;
  }
  void write(const std::uint8_t* data, std::size_t size) override {
    tx.insert(tx.end(), data, data + size);
  }
  std::deque<std::uint8_t> rx;
  std::vector<std::uint8_t> tx;
};

struct LinkRig {
  sensing::SensingTables tables = sensing::testing::synthetic_tables();
  FakeHal hal;
  FakeSerial serial;
  CoreParams params;
  GripperCore core{hal, params};
  CoreLink link{core, serial, 10};
  std::uint16_t seq = 0;
  std::uint8_t frame[p::kMaxFrameBytes] = {};
  std::uint8_t dec_buffer[p::kMaxPayloadBytes] = {};
  p::FrameDecoder host_decoder{dec_buffer, sizeof dec_buffer};

  LinkRig() { core.boot(tables); }
  template <class M>
  std::uint16_t send(const M& m) {
    const p::EncodeResult r = p::encode_message(m, seq, frame, sizeof frame);
    EXPECT_EQ(r.status, p::Status::kOk);
    serial.rx.insert(serial.rx.end(), frame, frame + r.size);
    return seq++;
  }
  void tick() {
    hal.time_us += 1000;
    link.poll(1 << 20);
    core.tick();
    link.after_tick(hal.time_us);
  }
  // Decodes what the device sent so far; calls f(frame) for each.
  template <class F>
  void received(F f) {
    for (std::uint8_t b : serial.tx)
      if (host_decoder.push(b) == p::Status::kFrame) f(host_decoder.frame());
    serial.tx.clear();
  }
};

TEST(CoreLink, HelloIsAnsweredAndStartGraspIsAckedAndStartsClosing) {
  LinkRig r;
  r.send(p::Hello{});
  p::StartGrasp g;
  g.mode = p::GraspMode::kToStepTarget;
  g.target_microsteps = 2000;
  g.speed_mm_per_s = 10.0f;  // 4000 microsteps/s: there in 0.6 s, within the 1 s heartbeat
  const std::uint16_t start_seq = r.send(g);
  r.tick();
  bool hello = false, ack = false;
  r.received([&](const p::Frame& f) {
    p::Hello h;
    p::Ack a;
    if (p::decode_message(f, &h) == p::Status::kOk) {
      hello = true;
      EXPECT_STREQ(h.firmware_version.data(), kFirmwareVersion);
    }
    if (p::decode_message(f, &a) == p::Status::kOk) {
      ack = true;
      EXPECT_EQ(a.acked_sequence, start_seq);
    }
  });
  EXPECT_TRUE(hello);
  EXPECT_TRUE(ack);
  EXPECT_EQ(r.core.state(), State::kClosing);
  int ticks = 1;
  for (; ticks < 3000 && r.core.state() != State::kHolding; ++ticks) r.tick();
  EXPECT_EQ(r.core.state(), State::kHolding) << to_string(r.core.fault());
  EXPECT_EQ(r.hal.position, 2000);
  // Telemetry every 10 ticks, with the state and position.
  int telemetry = 0;
  p::Telemetry last;
  r.tick();
  r.received([&](const p::Frame& f) {
    if (p::decode_message(f, &last) == p::Status::kOk) ++telemetry;
  });
  EXPECT_NEAR(telemetry, ticks / 10, 1);  // one per 10 ticks
  for (int k = 0; k < 10; ++k) r.tick();
  r.received([&](const p::Frame& f) { (void)p::decode_message(f, &last); });
  EXPECT_EQ(last.state, p::GripperState::kHolding);
  EXPECT_EQ(last.microsteps, 2000);
  EXPECT_EQ(r.host_decoder.counters().errors(), 0u);
  EXPECT_EQ(r.host_decoder.counters().dropped_frames, 0u);
}

TEST(CoreLink, WrongStateAndUnsupportedCommandsAreNackedWithTheirReason) {
  LinkRig r;
  const std::uint16_t open_ok = r.send(p::Open{});  // idle → opening (at 0: idle again)
  r.tick();
  r.tick();
  p::StartGrasp g;
  g.mode = p::GraspMode::kToStepTarget;
  g.target_microsteps = 20000;  // beyond max travel
  const std::uint16_t bad = r.send(g);
  p::TableChunk chunk;  // this rig gives the link no table store
  chunk.total_bytes = 4;
  chunk.data_bytes = 4;
  const std::uint16_t unsupported = r.send(chunk);
  const std::uint16_t unknown = r.send(p::GetParam{999});
  r.tick();
  std::vector<p::Nack> nacks;
  bool acked_open = false;
  r.received([&](const p::Frame& f) {
    p::Nack n;
    p::Ack a;
    if (p::decode_message(f, &n) == p::Status::kOk) nacks.push_back(n);
    if (p::decode_message(f, &a) == p::Status::kOk && a.acked_sequence == open_ok)
      acked_open = true;
  });
  EXPECT_TRUE(acked_open);
  ASSERT_EQ(nacks.size(), 3u);
  EXPECT_EQ(nacks[0].nacked_sequence, bad);
  EXPECT_EQ(nacks[0].reason, p::NackReason::kBadValue);
  EXPECT_EQ(nacks[1].nacked_sequence, unsupported);
  EXPECT_EQ(nacks[1].reason, p::NackReason::kUnsupported);
  EXPECT_EQ(nacks[2].nacked_sequence, unknown);
  EXPECT_EQ(nacks[2].reason, p::NackReason::kUnknownParam);
}

// What the device answered to each sequence number.
struct Answers {
  std::vector<std::pair<std::uint16_t, bool>> acks;  // (sequence, ack = true / nack = false)
  std::vector<p::NackReason> reasons;
  std::vector<p::ParamValue> values;
  std::vector<p::Hello> hellos;
  std::vector<p::Event> events;
  void take(const p::Frame& f) {
    p::Ack a;
    p::Nack n;
    p::ParamValue v;
    p::Hello h;
    p::Event e;
    if (p::decode_message(f, &a) == p::Status::kOk) acks.push_back({a.acked_sequence, true});
    if (p::decode_message(f, &n) == p::Status::kOk) {
      acks.push_back({n.nacked_sequence, false});
      reasons.push_back(n.reason);
    }
    if (p::decode_message(f, &v) == p::Status::kOk) values.push_back(v);
    if (p::decode_message(f, &h) == p::Status::kOk) hellos.push_back(h);
    if (p::decode_message(f, &e) == p::Status::kOk) events.push_back(e);
  }
};

TEST(CoreLink, ParametersAreReadAndSetOverTheWire) {
  LinkRig r;
  const auto id = [](ParamId pid) { return static_cast<std::uint16_t>(pid); };
  r.send(p::GetParam{id(ParamId::kMaxSpeedStepsPerS)});
  r.send(p::SetParam{id(ParamId::kMaxSpeedStepsPerS), 5000.0f});
  r.send(p::SetParam{id(ParamId::kStuckTicks), 1.5f});        // not whole
  r.send(p::SetParam{id(ParamId::kControlPeriodS), 0.002f});  // read-only
  r.send(p::SetParam{id(ParamId::kTelemetryEveryTicks), 1.0f});
  r.send(p::GetParam{id(ParamId::kMicrostepsPerMm)});
  r.tick();
  Answers a;
  r.received([&](const p::Frame& f) { a.take(f); });
  ASSERT_EQ(a.values.size(), 4u);
  EXPECT_EQ(a.values[0].value, r.params.max_speed_steps_per_s);
  EXPECT_EQ(a.values[1].value, 5000.0f);  // set answers with the value now in force
  EXPECT_EQ(r.core.params().max_speed_steps_per_s, 5000.0f);
  EXPECT_EQ(a.values[2].value, 1.0f);
  EXPECT_EQ(r.link.telemetry_every(), 1);
  EXPECT_EQ(a.values[3].value, r.tables.microsteps_per_mm);
  ASSERT_EQ(a.reasons.size(), 2u);
  EXPECT_EQ(a.reasons[0], p::NackReason::kBadValue);
  EXPECT_EQ(a.reasons[1], p::NackReason::kBadValue);
  // Telemetry now every tick.
  int telemetry = 0;
  for (int k = 0; k < 5; ++k) r.tick();
  r.received([&](const p::Frame& f) {
    p::Telemetry t;
    if (p::decode_message(f, &t) == p::Status::kOk) ++telemetry;
  });
  EXPECT_EQ(telemetry, 5);
}

class RamTableStore : public TableStore {
 public:
  virtual ~RamTableStore() = default;
  std::size_t capacity() const override { return bytes.size(); }
  bool begin(std::size_t total) override {
    ++begins;
    committed_ = false;
    return total <= bytes.size();
  }
  bool write(std::size_t offset, const std::uint8_t* data, std::size_t size) override {
    if (offset + size > bytes.size()) return false;
    std::copy(data, data + size, bytes.begin() + static_cast<std::ptrdiff_t>(offset));
    return true;
  }
  bool finish() override { return true; }
  bool commit() override { return committed_ = !refuse_commit; }
  bool committed() const override { return committed_; }
  const std::uint8_t* data() const override { return bytes.data(); }
  std::vector<std::uint8_t> bytes = std::vector<std::uint8_t>(8192);
  int begins = 0;
  bool refuse_commit = false;  // a store that cannot keep the blob
  bool committed_ = false;
};

struct UploadRig {
  sensing::SensingTables tables = sensing::testing::synthetic_tables();
  sensing::SensingTables staging;
  RamTableStore store;
  FakeHal hal;
  FakeSerial serial;
  CoreParams params;
  GripperCore core{hal, params};
  CoreLink link{core, serial, 0, TableUpload{&store, &staging, &tables}};
  std::uint16_t seq = 0;
  std::uint8_t frame[p::kMaxFrameBytes] = {};
  std::uint8_t dec_buffer[p::kMaxPayloadBytes] = {};
  p::FrameDecoder host_decoder{dec_buffer, sizeof dec_buffer};
  Answers answers;

  UploadRig() { core.boot(tables); }
  template <class M>
  std::uint16_t send(const M& m) {
    const p::EncodeResult r = p::encode_message(m, seq, frame, sizeof frame);
    EXPECT_EQ(r.status, p::Status::kOk);
    serial.rx.insert(serial.rx.end(), frame, frame + r.size);
    link.poll(1 << 20);
    core.tick();
    link.after_tick(hal.time_us += 1000);
    for (std::uint8_t b : serial.tx)
      if (host_decoder.push(b) == p::Status::kFrame) answers.take(host_decoder.frame());
    serial.tx.clear();
    return seq++;
  }
  bool acked(std::uint16_t s) const {
    for (const auto& a : answers.acks)
      if (a.first == s) return a.second;
    return false;
  }
  // Sends blob[from, to) in chunks; true if every chunk was acked.
  bool send_chunks(const std::vector<std::uint8_t>& blob, std::size_t from, std::size_t to,
                   std::size_t chunk_bytes = p::kMaxTableChunkBytes) {
    bool all = true;
    for (std::size_t at = from; at < to; at += chunk_bytes) {
      p::TableChunk c;
      c.offset = static_cast<std::uint32_t>(at);
      c.total_bytes = static_cast<std::uint32_t>(blob.size());
      c.data_bytes = static_cast<std::uint8_t>(std::min(chunk_bytes, to - at));
      std::copy(blob.begin() + static_cast<std::ptrdiff_t>(at),
                blob.begin() + static_cast<std::ptrdiff_t>(at + c.data_bytes), c.data.begin());
      all = acked(send(c)) && all;
    }
    return all;
  }
  std::uint16_t commit(const std::vector<std::uint8_t>& blob, std::uint32_t crc) {
    return send(p::TableCommit{static_cast<std::uint32_t>(blob.size()), crc});
  }
};

std::vector<std::uint8_t> blob_of(const sensing::SensingTables& t) {
  std::vector<std::uint8_t> blob(sensing::tables_blob_size());
  std::size_t written = 0;
  EXPECT_EQ(sensing::serialize_tables(t, blob.data(), blob.size(), &written),
            sensing::TablesStatus::kOk);
  blob.resize(written);
  return blob;
}

std::uint32_t crc_of(const std::vector<std::uint8_t>& blob) {
  return sensing::crc32(blob.data(), blob.size());
}

TEST(CoreLinkUpload, AValidUploadReplacesTheTablesOnlyAtTheCommit) {
  UploadRig r;
  r.send(p::Hello{});
  ASSERT_EQ(r.answers.hellos.size(), 1u);
  EXPECT_NE(r.answers.hellos[0].capabilities & p::kCapabilityTableUpload, 0u);
  sensing::SensingTables next = r.tables;
  next.detect_threshold_counts += 1.0f;  // a recognisably different, valid table
  const std::vector<std::uint8_t> blob = blob_of(next);
  ASSERT_TRUE(r.send_chunks(blob, 0, blob.size(), 199));  // odd chunk sizes
  EXPECT_EQ(r.tables.detect_threshold_counts, next.detect_threshold_counts - 1.0f);  // not yet
  EXPECT_FALSE(r.store.committed());
  EXPECT_TRUE(r.acked(r.commit(blob, crc_of(blob))));
  EXPECT_TRUE(r.store.committed());  // kept for the next boot
  EXPECT_EQ(r.tables.detect_threshold_counts, next.detect_threshold_counts);
  EXPECT_EQ(blob_of(r.tables), blob);
  EXPECT_EQ(r.core.state(), State::kIdle);
}

TEST(CoreLinkUpload, BadUploadsAreRefusedAndLeaveTheTablesInUse) {
  UploadRig r;
  const std::vector<std::uint8_t> before = blob_of(r.tables);
  sensing::SensingTables next = r.tables;
  next.detect_threshold_counts += 1.0f;
  std::vector<std::uint8_t> blob = blob_of(next);

  // Wrong CRC in the commit.
  ASSERT_TRUE(r.send_chunks(blob, 0, blob.size()));
  std::uint16_t s = r.commit(blob, crc_of(blob) ^ 1u);
  EXPECT_FALSE(r.acked(s));
  EXPECT_EQ(r.answers.reasons.back(), p::NackReason::kTableInvalid);
  EXPECT_EQ(blob_of(r.tables), before);

  // A chunk skipped: out of order, and the commit of an incomplete upload fails.
  ASSERT_TRUE(r.send_chunks(blob, 0, 400));
  EXPECT_FALSE(r.send_chunks(blob, 600, 800));
  EXPECT_EQ(r.answers.reasons.back(), p::NackReason::kTableOutOfOrder);
  EXPECT_FALSE(r.acked(r.commit(blob, crc_of(blob))));
  EXPECT_EQ(blob_of(r.tables), before);

  // Right CRC over the bytes, but the blob inside is corrupt (its own CRC fails).
  std::vector<std::uint8_t> corrupt = blob;
  corrupt[100] ^= 0xFF;
  ASSERT_TRUE(r.send_chunks(corrupt, 0, corrupt.size()));
  EXPECT_FALSE(r.acked(r.commit(corrupt, crc_of(corrupt))));
  EXPECT_EQ(blob_of(r.tables), before);

  // Valid blob of tables that fail their checks.
  sensing::SensingTables invalid = r.tables;
  invalid.level_count = 0;
  std::vector<std::uint8_t> invalid_blob(sensing::tables_blob_size());
  std::size_t written = 0;
  if (sensing::serialize_tables(invalid, invalid_blob.data(), invalid_blob.size(), &written) ==
      sensing::TablesStatus::kOk) {
    invalid_blob.resize(written);
    ASSERT_TRUE(r.send_chunks(invalid_blob, 0, invalid_blob.size()));
    EXPECT_FALSE(r.acked(r.commit(invalid_blob, crc_of(invalid_blob))));
    EXPECT_EQ(blob_of(r.tables), before);
  }

  // A store that cannot keep a good blob for the next boot: refused, and
  // nothing changes (the tables are put to use only once kept). None of the
  // refused uploads above was committed either.
  EXPECT_FALSE(r.store.committed());
  r.store.refuse_commit = true;
  ASSERT_TRUE(r.send_chunks(blob, 0, blob.size()));
  EXPECT_FALSE(r.acked(r.commit(blob, crc_of(blob))));
  EXPECT_EQ(r.answers.reasons.back(), p::NackReason::kTableInvalid);
  EXPECT_EQ(blob_of(r.tables), before);
  r.store.refuse_commit = false;

  // Too large for the store.
  p::TableChunk big;
  big.total_bytes = 100000;
  big.data_bytes = 10;
  EXPECT_FALSE(r.acked(r.send(big)));
  EXPECT_EQ(r.answers.reasons.back(), p::NackReason::kTableInvalid);

  // Not while the drive moves.
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 3000, 0.0f), CommandResult::kOk);
  EXPECT_FALSE(r.send_chunks(blob, 0, 200));
  EXPECT_EQ(r.answers.reasons.back(), p::NackReason::kWrongState);
  EXPECT_EQ(blob_of(r.tables), before);
  EXPECT_NE(r.core.state(), State::kFault);
}

TEST(CoreLink, ClearFaultOverTheWireLeavesTheSafeStateOnlyOnceTheCauseIsGone) {
  LinkRig r;
  r.hal.code[1] = 5000;  // out of range: fault
  r.tick();
  ASSERT_EQ(r.core.state(), State::kFault);
  // Accepted (params and tables are fine), but the next reading faults again.
  const std::uint16_t first = r.send(p::ClearFault{});
  r.tick();
  EXPECT_EQ(r.core.state(), State::kFault);
  r.hal.code[1] = 2000;
  const std::uint16_t second = r.send(p::ClearFault{});
  r.tick();
  EXPECT_EQ(r.core.state(), State::kIdle);  // homed at once: the switch is closed at 0
  Answers a;
  r.received([&](const p::Frame& f) { a.take(f); });
  ASSERT_EQ(a.acks.size(), 2u);
  EXPECT_EQ(a.acks[0], std::make_pair(first, true));
  EXPECT_EQ(a.acks[1], std::make_pair(second, true));
  int faults = 0;
  for (const p::Event& e : a.events) faults += e.kind == p::EventKind::kFault ? 1 : 0;
  EXPECT_EQ(faults, 2);
}

class RecordingHil : public HilSink {
 public:
  virtual ~RecordingHil() = default;
  void on_sensor_sample(const p::HilSensorSample& s) override { samples.push_back(s); }
  std::vector<p::HilSensorSample> samples;
};

TEST(CoreLink, HilSamplesGoToThePortsSinkAndHelloAdvertisesIt) {
  sensing::SensingTables tables = sensing::testing::synthetic_tables();
  FakeHal hal;
  FakeSerial serial;
  GripperCore core{hal, CoreParams{}};
  RecordingHil hil;
  CoreLink link{core, serial, 0, TableUpload{}, &hil};
  core.boot(tables);
  std::uint8_t frame[p::kMaxFrameBytes];
  const p::EncodeResult hello = p::encode_message(p::Hello{}, 0, frame, sizeof frame);
  serial.rx.insert(serial.rx.end(), frame, frame + hello.size);
  const p::EncodeResult sample = p::encode_message(
      p::HilSensorSample{1000, {1, 2, 3}, p::kSwitchOpenLimit}, 1, frame, sizeof frame);
  serial.rx.insert(serial.rx.end(), frame, frame + sample.size);
  link.poll();
  ASSERT_EQ(hil.samples.size(), 1u);
  EXPECT_EQ(hil.samples[0].adc_codes[2], 3);
  EXPECT_EQ(hil.samples[0].switches, p::kSwitchOpenLimit);
  std::uint8_t buf[p::kMaxPayloadBytes];
  p::FrameDecoder d(buf, sizeof buf);
  Answers a;
  for (std::uint8_t b : serial.tx)
    if (d.push(b) == p::Status::kFrame) a.take(d.frame());
  ASSERT_EQ(a.hellos.size(), 1u);
  EXPECT_NE(a.hellos[0].capabilities & p::kCapabilityHil, 0u);
  EXPECT_EQ(a.hellos[0].capabilities & p::kCapabilityTableUpload, 0u);
  EXPECT_TRUE(a.acks.empty());  // lock-step samples are not acked
}

TEST(CoreLink, PlantSamplesAreNoHeartbeat) {
  sensing::SensingTables tables = sensing::testing::synthetic_tables();
  FakeHal hal;
  FakeSerial serial;
  CoreParams params;
  params.heartbeat_timeout_ms = 100;
  GripperCore core{hal, params};
  RecordingHil hil;
  CoreLink link{core, serial, 0, TableUpload{}, &hil};
  core.boot(tables);
  ASSERT_EQ(core.start_grasp(GraspMode::kToStepTarget, 5000, 0.0f), CommandResult::kOk);
  std::uint8_t frame[p::kMaxFrameBytes];
  std::uint16_t seq = 0;
  for (int k = 0; k < 150 && core.state() != State::kFault; ++k) {
    hal.time_us += 1000;
    const p::EncodeResult r = p::encode_message(
        p::HilSensorSample{hal.time_us, {2000, 2000, 2000}, 0}, seq++, frame, sizeof frame);
    serial.rx.insert(serial.rx.end(), frame, frame + r.size);
    link.poll();
    core.tick();
  }
  EXPECT_EQ(core.state(), State::kFault);
  EXPECT_EQ(core.fault(), FaultCode::kHeartbeatLost);
  EXPECT_GE(hil.samples.size(), 100u);
}

// A line that echoes the device's bytes back (a loopback, a half-duplex
// adapter) and no host: its own telemetry and hello are no heartbeat, and
// its hello is not answered (it used to ping-pong hellos), so the gripper
// faults as with a silent line.
TEST(CoreLink, TheDevicesOwnFramesEchoedBackAreNoHostAndNoHeartbeat) {
  LinkRig r;
  r.params.heartbeat_timeout_ms = 100;
  GripperCore core{r.hal, r.params};
  CoreLink link{core, r.serial, 1};
  core.boot(r.tables);
  ASSERT_EQ(core.start_grasp(GraspMode::kToStepTarget, 5000, 0.0f), CommandResult::kOk);
  link.send_hello();  // the boot banner, echoed like everything else
  std::size_t hellos = 0;
  for (int k = 0; k < 300 && core.state() != State::kFault; ++k) {
    r.hal.time_us += 1000;
    r.serial.rx.insert(r.serial.rx.end(), r.serial.tx.begin(), r.serial.tx.end());
    r.serial.tx.clear();
    link.poll(1 << 20);
    core.tick();
    link.after_tick(r.hal.time_us);
    r.received([&](const p::Frame& f) { hellos += f.header.type == p::MessageType::kHello; });
  }
  EXPECT_EQ(core.state(), State::kFault);
  EXPECT_EQ(core.fault(), FaultCode::kHeartbeatLost);
  EXPECT_LE(hellos, 1u);
}

// The hello's own protocol_version must be this one (the frame header's
// version is checked by the decoder); a sequence gap right after the hello
// counts.
TEST(CoreLink, AHelloOfAnotherVersionIsNackedAndAGapAfterAHelloCounts) {
  LinkRig r;
  p::Hello other;
  other.protocol_version = 7;
  const std::uint16_t bad = r.send(other);
  r.tick();
  bool nacked = false, answered = false;
  r.received([&](const p::Frame& f) {
    p::Nack n;
    if (p::decode_message(f, &n) == p::Status::kOk) {
      nacked = n.nacked_sequence == bad && n.reason == p::NackReason::kBadValue;
    }
    answered = answered || f.header.type == p::MessageType::kHello;
  });
  EXPECT_TRUE(nacked);
  EXPECT_FALSE(answered);
  r.seq = 100;
  r.send(p::Hello{});  // a host that restarted at 100
  r.seq = 150;
  r.send(p::ClearFault{});
  r.tick();
  EXPECT_EQ(r.link.counters().sequence_gaps, 1u + 1u);  // 1 → 100 before the hello, then 101 → 150
  EXPECT_EQ(r.link.counters().dropped_frames, 99u + 49u);
}

TEST(CoreLink, ACorruptFrameIsCountedAndIgnoredAndAFaultIsSentAsAnEvent) {
  LinkRig r;
  p::StartGrasp g;
  g.mode = p::GraspMode::kToStepTarget;
  g.target_microsteps = 2000;
  r.send(g);
  r.serial.rx[r.serial.rx.size() / 2] ^= 0x5A;  // corrupt it
  r.tick();
  EXPECT_EQ(r.core.state(), State::kIdle);
  EXPECT_EQ(r.link.counters().errors(), 1u);
  r.send(g);
  r.tick();
  EXPECT_EQ(r.core.state(), State::kClosing);
  r.hal.code[0] = 5000;  // out of the ADC range
  r.tick();
  ASSERT_EQ(r.core.state(), State::kFault);
  bool fault_event = false;
  r.received([&](const p::Frame& f) {
    p::Event e;
    if (p::decode_message(f, &e) == p::Status::kOk && e.kind == p::EventKind::kFault) {
      fault_event = true;
      EXPECT_EQ(e.code, static_cast<std::uint16_t>(FaultCode::kAdcOutOfRange));
      EXPECT_EQ(e.finger, 0);
    }
  });
  EXPECT_TRUE(fault_event);
}

}  // namespace
}  // namespace ropegrip::firmware::core
