// The harness without QEMU: the image's application on the host behind the
// HIL byte stream, against the SIL in-process, on all three cases (the same
// arithmetic on both sides: every figure must agree exactly); and that the
// checks and the comparison can fail.
#include "ropegrip/firmware/ports/qemu/harness.hpp"

#include <gtest/gtest.h>

#include <string>

#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/firmware/ports/qemu/qemu_process.hpp"

namespace ropegrip::firmware::qemu::harness {
namespace {

struct Pair {
  RunLog sil;
  RunLog hil;
};

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const std::string& l : lines) s += l + "\n";
  return s;
}

Pair run_both(CaseKind kind) {
  const model::GripperConfig config = model::load_preset("paper");
  CaseSpec spec;
  spec.kind = kind;
  ExpectedParams expected{sil::core_params(config)};
  const auto hard = Clock::now() + std::chrono::seconds(120);
  Pair out;
  Plant sil_plant(config, spec.grasp, spec.start_closed_microsteps);
  SilDevice sil(sil_plant, kDefaultTables, expected.core);
  out.sil = run_case(sil, sil_plant, spec, expected, hard);
  check_case(spec, &out.sil);
  Plant plant(config, spec.grasp, spec.start_closed_microsteps);
  InProcessHil stream(kDefaultTables, paper_core_params(kDefaultTables));
  HilDevice device(stream, "HIL-host");
  out.hil = run_case(device, plant, spec, expected, hard);
  check_case(spec, &out.hil);
  return out;
}

void expect_identical(const Pair& p) {
  EXPECT_TRUE(p.sil.failures.empty()) << joined(p.sil.failures);
  EXPECT_TRUE(p.hil.failures.empty()) << joined(p.hil.failures);
  const Comparison c = compare_runs(p.hil, p.sil, Tolerances{});
  EXPECT_TRUE(c.failures.empty()) << joined(c.failures);
  EXPECT_TRUE(c.same_events);
  EXPECT_EQ(c.max_event_shift_ticks, 0);
  EXPECT_EQ(c.state_mismatches, 0);
  EXPECT_EQ(c.max_force_diff_n, 0.0);  // same code, same compiler: bit for bit
  EXPECT_EQ(c.max_microsteps_diff, 0);
  EXPECT_EQ(p.hil.ticks.size(), p.sil.ticks.size());
  EXPECT_GT(c.ticks_compared, 100u);
}

TEST(Harness, AForceLimitGraspRunsTheSameOverTheHilPairAsInTheSil) {
  const Pair p = run_both(CaseKind::kGrasp);
  expect_identical(p);
  EXPECT_EQ(p.hil.ticks.back().telemetry.state, p::GripperState::kHolding);
  EXPECT_NE(describe_events(p.hil).find("limit force"), std::string::npos);
}

TEST(Harness, AStuckSensorStreamEndsInTheSafeStateOnTheWire) {
  const Pair p = run_both(CaseKind::kStuckSensor);
  expect_identical(p);
  EXPECT_NE(describe_events(p.hil).find("sensor stuck"), std::string::npos);
}

TEST(Harness, ALostLinkEndsInTheSafeStateOnTheWire) {
  const Pair p = run_both(CaseKind::kLostLink);
  expect_identical(p);
  EXPECT_NE(describe_events(p.hil).find("heartbeat lost"), std::string::npos);
  EXPECT_GT(p.hil.ticks.back().plant_microsteps, 0);  // it stopped mid-closing
}

TEST(Harness, TheChecksAndTheComparisonCanFail) {
  Pair p = run_both(CaseKind::kGrasp);
  // A grasp run is no stuck-sensor run.
  CaseSpec stuck;
  stuck.kind = CaseKind::kStuckSensor;
  RunLog as_stuck = p.hil;
  as_stuck.failures.clear();
  check_case(stuck, &as_stuck);
  EXPECT_NE(joined(as_stuck.failures).find("no fault event"), std::string::npos)
      << joined(as_stuck.failures);

  RunLog shifted = p.hil;
  shifted.ticks[1000].telemetry.fingers[1].force_n += 0.2f;
  Comparison c = compare_runs(shifted, p.sil, Tolerances{});
  EXPECT_NEAR(c.max_force_diff_n, 0.2, 1e-4);
  EXPECT_NE(joined(c.failures).find("force estimates differ"), std::string::npos);

  RunLog other = p.hil;
  for (TickLog& t : other.ticks)
    for (p::Event& e : t.events)
      if (e.kind == p::EventKind::kContact)
        e.finger = static_cast<std::uint8_t>((e.finger + 1) % 3);
  c = compare_runs(other, p.sil, Tolerances{});
  EXPECT_FALSE(c.same_events);
  EXPECT_NE(joined(c.failures).find("the events differ"), std::string::npos);

  RunLog shorter = p.hil;
  shorter.ticks.back().telemetry.state = p::GripperState::kOpening;
  c = compare_runs(shorter, p.sil, Tolerances{});
  EXPECT_NE(joined(c.failures).find("final states differ"), std::string::npos);
}

TEST(QemuProcess, AMissingImageIsNamed) {
  QemuOptions o;
  o.elf = "/nonexistent/ropegrip-qemu.elf";
  try {
    QemuProcess q(o, Clock::now() + std::chrono::seconds(5));
    FAIL() << "no error";
  } catch (const HarnessError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ropegrip-qemu.elf"), std::string::npos);
  }
}

TEST(QemuProcess, TheCommandLineIsDeterministicAndBinarySafe) {
  QemuOptions o;
  o.elf = "image.elf";
  std::string line;
  for (const std::string& a : qemu_command(o, 1234)) line += a + " ";
  EXPECT_NE(line.find("-machine stm32vldiscovery"), std::string::npos);
  EXPECT_NE(line.find("-icount shift=0"), std::string::npos);
  EXPECT_NE(line.find("-semihosting-config enable=on,target=native"), std::string::npos);
  EXPECT_NE(line.find("-kernel image.elf"), std::string::npos);
  EXPECT_NE(line.find("socket,id=s0,host=127.0.0.1,port=1234,server=on,wait=on,nodelay=on"),
            std::string::npos);
  EXPECT_NE(line.find("-serial chardev:s0"), std::string::npos);
}

}  // namespace
}  // namespace ropegrip::firmware::qemu::harness
