// The protocol glue with byte strings: commands in → ack/nack and state
// changes, events and telemetry out, corrupt frames counted and ignored.
#include "ropegrip/firmware/core/core_link.hpp"

#include <gtest/gtest.h>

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
    link.poll();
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
  const std::uint16_t unsupported = r.send(p::GetParam{});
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
  ASSERT_EQ(nacks.size(), 2u);
  EXPECT_EQ(nacks[0].nacked_sequence, bad);
  EXPECT_EQ(nacks[0].reason, p::NackReason::kBadValue);
  EXPECT_EQ(nacks[1].nacked_sequence, unsupported);
  EXPECT_EQ(nacks[1].reason, p::NackReason::kUnsupported);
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
