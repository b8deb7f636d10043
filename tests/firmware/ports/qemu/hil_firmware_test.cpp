// The QEMU image's application on the host: the banner, exactly one tick
// per sensor sample with the step position last, the host's frames handled
// before the tick they precede, answers in the fault state, the sensing
// probe, and the image's built-in parameters against the SIL's.
#include "ropegrip/firmware/ports/qemu/hil_firmware.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/firmware/ports/qemu/harness.hpp"
#include "ropegrip/firmware/ports/sil/twin_hal.hpp"
#include "ropegrip/model/gripper_config.hpp"

namespace ropegrip::firmware::qemu {
namespace {

namespace p = ropegrip::protocol;
using harness::MemoryPort;

template <class M>
void append(const M& m, std::uint16_t seq, std::vector<std::uint8_t>* out) {
  std::uint8_t frame[p::kMaxFrameBytes];
  const p::EncodeResult r = p::encode_message(m, seq, frame, sizeof frame);
  ASSERT_EQ(r.status, p::Status::kOk);
  out->insert(out->end(), frame, frame + r.size);
}

struct Frames {
  std::vector<p::MessageType> types;
  std::vector<p::HilStepPosition> steps;
  std::vector<p::Ack> acks;
  std::vector<p::Event> events;
  std::vector<p::Telemetry> telemetry;
  p::Hello hello;
};

class Decoder {
 public:
  Frames decode(const std::vector<std::uint8_t>& bytes) {
    Frames f;
    for (const std::uint8_t b : bytes) {
      if (decoder_.push(b) != p::Status::kFrame) continue;
      const p::Frame& frame = decoder_.frame();
      f.types.push_back(frame.header.type);
      p::HilStepPosition s;
      p::Ack a;
      p::Event e;
      p::Telemetry t;
      if (p::decode_message(frame, &s) == p::Status::kOk) f.steps.push_back(s);
      if (p::decode_message(frame, &a) == p::Status::kOk) f.acks.push_back(a);
      if (p::decode_message(frame, &e) == p::Status::kOk) f.events.push_back(e);
      if (p::decode_message(frame, &t) == p::Status::kOk) f.telemetry.push_back(t);
      (void)p::decode_message(frame, &f.hello);
    }
    return f;
  }

 private:
  std::uint8_t buffer_[p::kMaxPayloadBytes] = {};
  p::FrameDecoder decoder_{buffer_, sizeof buffer_};
};

p::HilSensorSample sample(std::uint32_t time_us, bool at_open_limit, std::uint16_t code = 2048) {
  p::HilSensorSample s;
  s.time_us = time_us;
  s.adc_codes = {code, static_cast<std::uint16_t>(code + 1), static_cast<std::uint16_t>(code + 2)};
  s.switches = at_open_limit ? p::kSwitchOpenLimit : 0;
  return s;
}

class HilFirmwareTest : public ::testing::Test {
 protected:
  // Feeds bytes and polls until they are used up; returns the output.
  Frames feed(const std::vector<std::uint8_t>& bytes) {
    port_.push_input(bytes);
    while (!port_.input_empty()) fw_.poll(1 << 20);
    return out_.decode(port_.take_output());
  }
  Frames step(std::uint32_t time_us, bool at_open_limit, std::uint16_t code = 2048) {
    std::vector<std::uint8_t> bytes;
    append(sample(time_us, at_open_limit, code), seq_++, &bytes);
    return feed(bytes);
  }

  MemoryPort port_;
  HilFirmware fw_{port_, kDefaultTables, paper_core_params(kDefaultTables)};
  Decoder out_;
  std::uint16_t seq_ = 0;
};

TEST_F(HilFirmwareTest, TheBannerIsAHelloThatOffersTheHilPair) {
  fw_.send_banner();
  const Frames f = out_.decode(port_.take_output());
  ASSERT_EQ(f.types.size(), 1u);
  EXPECT_EQ(f.types[0], p::MessageType::kHello);
  EXPECT_STREQ(f.hello.firmware_version.data(), core::kFirmwareVersion);
  EXPECT_NE(f.hello.capabilities & p::kCapabilityHil, 0u);
  EXPECT_EQ(f.hello.capabilities & p::kCapabilityTableUpload, 0u);  // 8 KB RAM: no staging copy
}

TEST_F(HilFirmwareTest, NothingTicksWithoutASampleAndEachSampleIsOneTick) {
  std::vector<std::uint8_t> bytes;
  append(p::Hello{}, seq_++, &bytes);
  const Frames hello = feed(bytes);
  ASSERT_EQ(hello.types.size(), 1u);  // the answer to hello, no tick
  EXPECT_FALSE(fw_.booted());
  EXPECT_EQ(fw_.ticks(), 0u);

  const Frames first = step(0, true);  // the first sample boots: at the switch, idle
  EXPECT_TRUE(fw_.booted());
  EXPECT_EQ(fw_.ticks(), 1u);
  EXPECT_EQ(fw_.core().state(), core::State::kIdle);
  ASSERT_EQ(first.steps.size(), 1u);
  EXPECT_EQ(first.types.back(), p::MessageType::kHilStepPosition);  // last, after the telemetry
  EXPECT_EQ(first.steps[0].time_us, 0u);

  // Two samples in one write: two ticks, two step positions, in order.
  bytes.clear();
  append(sample(1000, true), seq_++, &bytes);
  append(sample(2000, true), seq_++, &bytes);
  port_.push_input(bytes);
  EXPECT_TRUE(fw_.poll(1 << 20));
  EXPECT_EQ(fw_.ticks(), 2u);  // stops right after the first sample
  EXPECT_TRUE(fw_.poll(1 << 20));
  EXPECT_EQ(fw_.ticks(), 3u);
  EXPECT_FALSE(fw_.poll(1 << 20));
  const Frames two = out_.decode(port_.take_output());
  ASSERT_EQ(two.steps.size(), 2u);
  EXPECT_EQ(two.steps[0].time_us, 1000u);
  EXPECT_EQ(two.steps[1].time_us, 2000u);
}

TEST_F(HilFirmwareTest, HostFramesBeforeASampleAreHandledBeforeItsTick) {
  step(0, true);
  ASSERT_EQ(fw_.core().state(), core::State::kIdle);
  std::vector<std::uint8_t> bytes;
  p::StartGrasp start;
  start.mode = p::GraspMode::kToStepTarget;
  start.target_microsteps = 400;
  const std::uint16_t start_seq = seq_++;
  append(start, start_seq, &bytes);
  append(sample(1000, true), seq_++, &bytes);
  const Frames f = feed(bytes);
  ASSERT_EQ(f.acks.size(), 1u);
  EXPECT_EQ(f.acks[0].acked_sequence, start_seq);
  EXPECT_EQ(f.types.front(), p::MessageType::kAck);
  EXPECT_EQ(f.types.back(), p::MessageType::kHilStepPosition);
  EXPECT_EQ(fw_.core().state(), core::State::kClosing);  // the tick ran on the new command
}

TEST_F(HilFirmwareTest, AFaultStillAnswersEverySampleAndTheDriveStaysPut) {
  step(0, false);  // not at the switch: homing, the drive moves open
  ASSERT_EQ(fw_.core().state(), core::State::kHoming);
  for (std::uint32_t t = 1000; t < 20000; t += 1000) step(t, false);
  const std::int32_t moved = fw_.hal().position();
  EXPECT_LT(moved, 0);
  const Frames bad = step(20000, false, 0xFFFF);  // a code past the ADC's range
  EXPECT_EQ(fw_.core().state(), core::State::kFault);
  EXPECT_FALSE(fw_.hal().motor_enabled());
  ASSERT_EQ(bad.events.size(), 1u);
  EXPECT_EQ(bad.events[0].code, static_cast<std::uint16_t>(core::FaultCode::kAdcOutOfRange));
  for (std::uint32_t t = 21000; t < 30000; t += 1000) {
    const Frames f = step(t, false);
    ASSERT_EQ(f.steps.size(), 1u) << t;
    EXPECT_EQ(f.steps[0].time_us, t);
    EXPECT_EQ(f.steps[0].microsteps, fw_.hal().position());
  }
  EXPECT_EQ(fw_.hal().position(), bad.steps.at(0).microsteps);
}

class CountingProbe final : public core::SensingProbe {
 public:
  void before_sensing() override { ++before; }
  void after_sensing() override {
    ++after;
    EXPECT_EQ(before, after);  // bracketed, never nested
  }
  int before = 0;
  int after = 0;
};

TEST_F(HilFirmwareTest, TheProbeBracketsEachSensingUpdateAndNothingElse) {
  CountingProbe probe;
  fw_.core().set_sensing_probe(&probe);
  step(0, false);  // homing runs no sensing
  step(1000, false);
  EXPECT_EQ(probe.before, 0);
  step(2000, true);  // the switch: idle, and the sensing runs in that tick
  EXPECT_EQ(fw_.core().state(), core::State::kIdle);
  EXPECT_EQ(probe.before, 1);
  for (std::uint32_t t = 3000; t < 13000; t += 1000) step(t, true);
  EXPECT_EQ(probe.before, 11);
  EXPECT_EQ(probe.after, 11);
  fw_.core().set_sensing_probe(nullptr);
  step(13000, true);
  EXPECT_EQ(probe.before, 11);
}

TEST(HilFirmwareParams, TheImagesBuiltInParametersAreThoseTheSilDerivesFromThePaperPreset) {
  const core::CoreParams sil = sil::core_params(model::load_preset("paper"));
  const core::CoreParams image = paper_core_params(kDefaultTables);
  EXPECT_EQ(image.control_period_s, sil.control_period_s);
  EXPECT_EQ(image.max_speed_steps_per_s, sil.max_speed_steps_per_s);
  EXPECT_EQ(image.acceleration_steps_per_s2, sil.acceleration_steps_per_s2);
  EXPECT_EQ(image.max_travel_microsteps, sil.max_travel_microsteps);
  EXPECT_EQ(image.stuck_ticks, sil.stuck_ticks);
  EXPECT_EQ(image.heartbeat_timeout_ms, sil.heartbeat_timeout_ms);
  EXPECT_EQ(image.homing_speed_steps_per_s, sil.homing_speed_steps_per_s);
  EXPECT_EQ(image.baseline_ticks, sil.baseline_ticks);
}

}  // namespace
}  // namespace ropegrip::firmware::qemu
