// Force-controlled grasps (issue 8 item 2) through the virtual gripper's pty:
// the firmware closes to a target force on its own estimate and holds it;
// judged on the twin's true force (plant_truth).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/sensing/finger_sensing.hpp"
#include "sil_process.hpp"

namespace ropegrip::firmware::sil {
namespace {

namespace p = ropegrip::protocol;
using testing::SilProcess;

struct Outcome {
  double peak_n = 0.0;     // largest mean true force of the fingers in contact
  double settled_n = 0.0;  // the same, 300 ticks after the settled event
  double settle_s = 0.0;   // start → settled event
  bool settled = false;
};

double mean_true_in_contact(const p::PlantTruth& t) {
  double sum = 0.0;
  int n = 0;
  for (const p::FingerTruth& f : t.fingers) {
    if (!f.in_contact) continue;
    sum += f.true_force_n;
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

// Connects, says hello and waits for idle; then starts a grasp.
bool start_grasp_when_idle(SilProcess& sil, p::GraspMode mode, float force_n) {
  sil.connect();
  sil.send(p::Hello{});
  p::Telemetry t;
  const bool idle = sil.receive([&](const p::Frame& f) {
    return p::decode_message(f, &t) == p::Status::kOk && t.state == p::GripperState::kIdle;
  });
  p::StartGrasp start;
  start.mode = mode;
  start.force_limit_n = force_n;
  sil.send(start);
  return idle;
}

Outcome force_grasp(double diameter_mm, float target_n) {
  char d[16];
  std::snprintf(d, sizeof d, "%.0f", diameter_mm);
  SilProcess sil({"--pty", "--fast", "--telemetry-every", "1", "--diameter-mm", d, "--contact-node",
                  "13", "--start-closed-microsteps", "0"});
  EXPECT_TRUE(start_grasp_when_idle(sil, p::GraspMode::kForceControl, target_n));
  p::Telemetry t;
  Outcome out;
  std::uint32_t start_us = 0, settled_us = 0;
  int after = 0;
  EXPECT_TRUE(sil.receive(
      [&](const p::Frame& f) {
        p::Event e;
        p::PlantTruth truth;
        if (p::decode_message(f, &t) == p::Status::kOk && start_us == 0) start_us = t.time_us;
        if (p::decode_message(f, &e) == p::Status::kOk && e.kind == p::EventKind::kLimit) {
          EXPECT_EQ(e.code, static_cast<std::uint16_t>(core::LimitCode::kForceSettled));
          out.settled = true;
          settled_us = e.time_us;
        }
        if (p::decode_message(f, &truth) == p::Status::kOk) {
          const double mean = mean_true_in_contact(truth);
          out.peak_n = std::max(out.peak_n, mean);
          if (out.settled && ++after >= 300) {
            out.settled_n = mean;
            return true;
          }
        }
        return false;
      },
      120000));
  out.settle_s = (settled_us - start_us) * 1e-6;
  return out;
}

TEST(SilForceControl, GraspsSettleWithinThreePercentWithAtMostFivePercentOvershoot) {
  for (double diameter : {80.0, 90.0, 100.0}) {
    for (float target : {2.0f, 5.0f, 10.0f}) {
      const Outcome o = force_grasp(diameter, target);
      const double error = (o.settled_n - target) / target;
      const double overshoot = std::max(0.0, (o.peak_n - target) / target);
      std::printf(
          "D %.0f mm, target %4.1f N: settled %.3f N (%+.2f %%), overshoot %.2f %%, settled "
          "after %.2f s\n",
          diameter, target, o.settled_n, 100.0 * error, 100.0 * overshoot, o.settle_s);
      EXPECT_TRUE(o.settled);
      EXPECT_LE(std::fabs(error), 0.03) << diameter << " mm, " << target << " N";
      EXPECT_LE(overshoot, 0.05) << diameter << " mm, " << target << " N";
    }
  }
}

// Issue 8 item 3 over the wire: the telemetry carries each finger's object
// compliance once the grasp holds (docs/sensing.md §7).
TEST(SilObjectStiffness, TheTelemetryCarriesTheObjectsStiffnessOnceTheGraspHolds) {
  SilProcess sil({"--pty", "--fast", "--telemetry-every", "1", "--diameter-mm", "90",
                  "--contact-node", "13", "--seed", "3", "--object-stiffness-n-per-mm", "5",
                  "--start-closed-microsteps", "0"});
  ASSERT_TRUE(start_grasp_when_idle(sil, p::GraspMode::kToForceLimit, 10.0f));
  p::Telemetry t;
  int holding_ticks = 0;
  bool estimate_while_closing = false;
  ASSERT_TRUE(sil.receive(
      [&](const p::Frame& f) {
        if (p::decode_message(f, &t) != p::Status::kOk) return false;
        for (const p::FingerTelemetry& fi : t.fingers)
          if (t.state != p::GripperState::kHolding && (fi.flags & p::kFingerFlagObject))
            estimate_while_closing = true;
        // Three fingers in turn, 39 column pairs each: ~120 ticks.
        return t.state == p::GripperState::kHolding && ++holding_ticks >= 300;
      },
      120000));
  EXPECT_FALSE(estimate_while_closing);  // the fit runs while the drive is still
  sensing::ObjectEstimate e[3];
  for (int i = 0; i < 3; ++i) {
    const p::FingerTelemetry& fi = t.fingers[static_cast<std::size_t>(i)];
    ASSERT_TRUE(fi.contact) << "finger " << i;
    ASSERT_TRUE(fi.flags & p::kFingerFlagObject) << "finger " << i;
    e[i] = sensing::ObjectEstimate{1, fi.object_compliance_mm_per_n, fi.object_sigma_mm_per_n};
    std::printf("finger %d: %.4f +- %.4f mm/N\n", i + 1,
                static_cast<double>(e[i].compliance_mm_per_n),
                static_cast<double>(e[i].sigma_mm_per_n));
  }
  const float k = sensing::object_stiffness_n_per_mm(sensing::combine_object_estimates(e, 3));
  std::printf("object: %.3f N/mm (true 5)\n", static_cast<double>(k));
  EXPECT_NEAR(k, 5.0, 0.5);
}

}  // namespace
}  // namespace ropegrip::firmware::sil
