// The virtual gripper driven through its pty as the studio drives it: the
// handshake, a force-limited grasp, and what it reports against the twin
// run on its own (`ropegrip simulate`) and the offline estimator
// (`ropegrip experiment`) on the same case.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <thread>
#include <vector>

#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/core/params.hpp"
#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/twin/gripper_twin.hpp"
#include "sil_process.hpp"

namespace ropegrip::firmware::sil {
namespace {

namespace p = ropegrip::protocol;
using testing::SilProcess;

struct Tick {
  p::Telemetry telemetry;
  p::PlantTruth truth;
};

// Sends hello and waits for the device's.
p::Hello handshake(SilProcess& sil) {
  sil.send(p::Hello{});
  p::Hello h;
  EXPECT_TRUE(
      sil.receive([&](const p::Frame& f) { return p::decode_message(f, &h) == p::Status::kOk; }));
  return h;
}

p::GripperState wait_for_state(SilProcess& sil, p::GripperState want) {
  p::Telemetry t;
  sil.receive([&](const p::Frame& f) {
    return p::decode_message(f, &t) == p::Status::kOk && t.state == want;
  });
  return t.state;
}

// The first ack or nack of `sequence`: true for ack.
bool answered_ok(SilProcess& sil, std::uint16_t sequence, p::NackReason* reason = nullptr) {
  bool ok = false;
  EXPECT_TRUE(sil.receive([&](const p::Frame& f) {
    p::Ack a;
    p::Nack n;
    if (p::decode_message(f, &a) == p::Status::kOk && a.acked_sequence == sequence) {
      ok = true;
      return true;
    }
    if (p::decode_message(f, &n) == p::Status::kOk && n.nacked_sequence == sequence) {
      if (reason) *reason = n.reason;
      return true;
    }
    return false;
  }));
  return ok;
}

// Mean |F̂ − F| / F over samples above 5 % of each finger's true peak, the
// experiment's definition (docs/sensing.md §5).
double mean_rel_error(const std::vector<Tick>& ticks) {
  double sum = 0.0;
  long n = 0;
  for (int i = 0; i < p::kFingerCount; ++i) {
    double peak = 0.0;
    for (const Tick& t : ticks) peak = std::max<double>(peak, t.truth.fingers[i].true_force_n);
    for (const Tick& t : ticks) {
      const double truth = t.truth.fingers[i].true_force_n;
      if (truth <= 0.05 * peak) continue;
      sum += std::abs(t.telemetry.fingers[i].force_n - truth) / truth;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : 1.0;
}

TEST(SilPty, AForceLimitedGraspMatchesTheTwinAndTheOfflineEstimator) {
  SilProcess sil({"--pty", "--fast", "--telemetry-every", "1", "--diameter-mm", "90",
                  "--contact-node", "13", "--seed", "1"});
  sil.connect();
  const p::Hello hello = handshake(sil);
  EXPECT_EQ(hello.protocol_version, p::kProtocolVersion);
  EXPECT_NE(hello.capabilities & p::kCapabilityTableUpload, 0u);
  wait_for_state(sil, p::GripperState::kIdle);  // homed

  p::StartGrasp start;
  start.mode = p::GraspMode::kToForceLimit;
  start.force_limit_n = 10.0f;
  const std::uint16_t seq = sil.send(start);

  std::vector<Tick> ticks;
  std::vector<p::Event> events;
  bool acked = false;
  bool have_telemetry = false;
  int held_ticks = 0;
  Tick current;
  ASSERT_TRUE(sil.receive(
      [&](const p::Frame& f) {
        p::Ack a;
        p::Event e;
        if (p::decode_message(f, &a) == p::Status::kOk && a.acked_sequence == seq) acked = true;
        if (p::decode_message(f, &e) == p::Status::kOk) events.push_back(e);
        if (p::decode_message(f, &current.telemetry) == p::Status::kOk) have_telemetry = true;
        if (have_telemetry && p::decode_message(f, &current.truth) == p::Status::kOk) {
          EXPECT_EQ(current.truth.time_us, current.telemetry.time_us);  // the pair belongs together
          if (acked) ticks.push_back(current);
          have_telemetry = false;
          if (current.telemetry.state == p::GripperState::kHolding) ++held_ticks;
        }
        return held_ticks >= 300;
      },
      120000));
  ASSERT_TRUE(acked);
  EXPECT_EQ(sil.counters().errors(), 0u);
  EXPECT_EQ(sil.counters().dropped_frames, 0u);
  for (std::size_t k = 1; k < ticks.size(); ++k)  // every control tick, none lost
    ASSERT_EQ(ticks[k].telemetry.time_us - ticks[k - 1].telemetry.time_us, 1000u) << k;

  // Events: a contact, then the force limit.
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events.front().kind, p::EventKind::kContact);
  bool limit = false;
  for (const p::Event& e : events) limit = limit || e.kind == p::EventKind::kLimit;
  EXPECT_TRUE(limit);

  // 1. The twin behind the pty is the twin of `ropegrip simulate`: at every
  // drive position both visited, the true contact forces agree.
  const model::GripperConfig config = model::load_preset("paper");
  twin::GraspCase grasp;
  grasp.diameter_mm = 90.0;
  grasp.contact_node = 13;
  grasp.seed = 1;
  const twin::GraspRun run = twin::simulate_grasp(config, grasp);
  std::map<long, const twin::TwinSample*> by_position;
  for (std::size_t k = 0; k < run.samples.size(); ++k) {
    if (run.force_reached_tick >= 0 && static_cast<long>(k) > run.force_reached_tick) break;
    by_position.emplace(run.samples[k].microsteps, &run.samples[k]);
  }
  int matched = 0;
  double worst_n = 0.0;
  long last_position = -1;
  for (const Tick& t : ticks) {
    if (t.telemetry.state != p::GripperState::kClosing &&
        t.telemetry.state != p::GripperState::kContact)
      continue;
    if (t.truth.plant_microsteps <= last_position) continue;  // closing only (backlash)
    last_position = t.truth.plant_microsteps;
    const auto it = by_position.find(t.truth.plant_microsteps);
    if (it == by_position.end()) continue;
    ++matched;
    for (int i = 0; i < p::kFingerCount; ++i)
      worst_n = std::max(worst_n,
                         std::abs(static_cast<double>(t.truth.fingers[i].true_force_n) -
                                  it->second->fingers[static_cast<std::size_t>(i)].true_force_n));
  }
  std::printf("SIL vs simulate: %d drive positions in common, worst true-force difference %.2e N\n",
              matched, worst_n);
  EXPECT_GE(matched, 200);
  EXPECT_LT(worst_n, 2e-3);

  // 2. The firmware's model-method forces are as good as the offline
  // estimator's on the same case (same tables, same sensing library).
  const experiment::GraspEstimates offline = experiment::estimate_grasp(kDefaultTables, run);
  experiment::ScoreSums paper_sums, model_sums;
  experiment::score_grasp(kDefaultTables, run, offline, &paper_sums, &model_sums);
  const double offline_error = model_sums.rel / static_cast<double>(model_sums.n);
  const double sil_error = mean_rel_error(ticks);
  std::printf("mean relative force error: SIL firmware %.2f %%, offline estimator %.2f %%\n",
              100.0 * sil_error, 100.0 * offline_error);
  EXPECT_LT(sil_error, 0.05);
  EXPECT_NEAR(sil_error, offline_error, 0.015);

  // 3. It held where the firmware's estimate reached 10 N; `simulate` holds
  // where the true force did. Both brake from the closing speed after the
  // limit, so the held forces differ by the estimate's error only.
  const Tick& last = ticks.back();
  double mean_true = 0.0, mean_estimate = 0.0, simulate_held = 0.0;
  for (int i = 0; i < p::kFingerCount; ++i) {
    mean_true += last.truth.fingers[i].true_force_n / p::kFingerCount;
    mean_estimate += last.telemetry.fingers[i].force_n / p::kFingerCount;
    simulate_held +=
        run.samples.back().fingers[static_cast<std::size_t>(i)].true_force_n / p::kFingerCount;
  }
  std::printf(
      "held at %d microsteps: mean true force %.3f N, firmware estimate %.3f N; simulate held at "
      "%ld microsteps, %.3f N\n",
      last.telemetry.microsteps, mean_true, mean_estimate, run.samples.back().microsteps,
      simulate_held);
  EXPECT_EQ(last.telemetry.state, p::GripperState::kHolding);
  EXPECT_GE(mean_estimate, 10.0);
  EXPECT_NEAR(mean_true, simulate_held, 0.03 * simulate_held);
}

TEST(SilPty, GarbageIsCountedAndTheNextFrameIsAnswered) {
  SilProcess sil({"--pty", "--fast"});
  sil.connect();
  const std::uint8_t garbage[] = {0x00, 0x13, 0x37, 0xFF, 0x42, 0x00, 0x05, 0x01, 0x02, 0x00};
  sil.write_bytes(garbage, sizeof garbage);
  const p::Hello hello = handshake(sil);
  EXPECT_STREQ(hello.firmware_version.data(), "ropegrip-0.1.0");
  // A parameter round trip on the same line.
  const auto id = static_cast<std::uint16_t>(core::ParamId::kMicrostepsPerMm);
  sil.send(p::GetParam{id});
  p::ParamValue v;
  ASSERT_TRUE(
      sil.receive([&](const p::Frame& f) { return p::decode_message(f, &v) == p::Status::kOk; }));
  EXPECT_EQ(v.param_id, id);
  EXPECT_FLOAT_EQ(v.value, kDefaultTables.microsteps_per_mm);
}

TEST(SilPty, ATableUploadIsAppliedOnlyWhenValid) {
  SilProcess sil({"--pty", "--fast"});
  sil.connect();
  handshake(sil);
  wait_for_state(sil, p::GripperState::kIdle);
  std::vector<std::uint8_t> blob(kDefaultTablesBlob,
                                 kDefaultTablesBlob + sizeof kDefaultTablesBlob);
  const auto upload = [&](const std::vector<std::uint8_t>& bytes) {
    for (std::size_t at = 0; at < bytes.size(); at += p::kMaxTableChunkBytes) {
      p::TableChunk c;
      c.offset = static_cast<std::uint32_t>(at);
      c.total_bytes = static_cast<std::uint32_t>(bytes.size());
      c.data_bytes = static_cast<std::uint8_t>(std::min(p::kMaxTableChunkBytes, bytes.size() - at));
      std::copy(bytes.begin() + static_cast<std::ptrdiff_t>(at),
                bytes.begin() + static_cast<std::ptrdiff_t>(at + c.data_bytes), c.data.begin());
      if (!answered_ok(sil, sil.send(c))) return false;
    }
    p::NackReason reason = p::NackReason::kUnsupported;
    const bool ok =
        answered_ok(sil,
                    sil.send(p::TableCommit{static_cast<std::uint32_t>(bytes.size()),
                                            sensing::crc32(bytes.data(), bytes.size())}),
                    &reason);
    if (!ok) {
      EXPECT_EQ(reason, p::NackReason::kTableInvalid);
    }
    return ok;
  };
  EXPECT_TRUE(upload(blob));
  blob[200] ^= 0x10;  // the blob's own CRC no longer holds
  EXPECT_FALSE(upload(blob));
  // Still a working gripper on the tables it had.
  p::StartGrasp start;
  start.mode = p::GraspMode::kToStepTarget;
  start.target_microsteps = 800;
  EXPECT_TRUE(answered_ok(sil, sil.send(start)));
  EXPECT_EQ(wait_for_state(sil, p::GripperState::kHolding), p::GripperState::kHolding);
}

TEST(SilPty, EndsOnSigtermEvenWhileItWaitsForAReaderThatWentAway) {
  // Fast mode waits for the reader; a long homing fills the pty at once.
  // The destructor's SIGTERM must still end it (it fails the test after 10 s).
  const auto start = std::chrono::steady_clock::now();
  {
    SilProcess sil(
        {"--pty", "--fast", "--telemetry-every", "1", "--start-closed-microsteps", "3000"});
    sil.connect();
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // nobody reads
    EXPECT_TRUE(sil.running());  // homing 3000 microsteps: still at it, blocked on the pty
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(8));
}

TEST(SilPty, ALostLinkIsTheSafeStateSeenOnTheWire) {
  // Real time, 300 ms heartbeat: the host starts a grasp and then falls silent.
  SilProcess sil({"--pty", "--heartbeat-ms", "300", "--start-closed-microsteps", "0"});
  sil.connect();
  handshake(sil);
  p::StartGrasp start;
  start.mode = p::GraspMode::kToStepTarget;
  start.target_microsteps = 4000;
  ASSERT_TRUE(answered_ok(sil, sil.send(start)));
  p::Event fault;
  bool got = false;
  ASSERT_TRUE(sil.receive(
      [&](const p::Frame& f) {
        got = p::decode_message(f, &fault) == p::Status::kOk && fault.kind == p::EventKind::kFault;
        return got;
      },
      10000));
  EXPECT_EQ(fault.code, static_cast<std::uint16_t>(core::FaultCode::kHeartbeatLost));
  EXPECT_EQ(wait_for_state(sil, p::GripperState::kFault), p::GripperState::kFault);
  // The drive stays where it stopped.
  p::Telemetry a, b;
  sil.receive([&](const p::Frame& f) { return p::decode_message(f, &a) == p::Status::kOk; });
  sil.receive([&](const p::Frame& f) {
    return p::decode_message(f, &b) == p::Status::kOk && b.time_us >= a.time_us + 50000;
  });
  EXPECT_EQ(a.microsteps, b.microsteps);
  EXPECT_EQ(b.state, p::GripperState::kFault);
}

}  // namespace
}  // namespace ropegrip::firmware::sil
