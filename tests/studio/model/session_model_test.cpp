// The data model: series per finger, the actual force and the relative
// error only with plant_truth, state changes and events in the log, the
// device clock's wrap and reset, and memory bounded by the window.
#include "ropegrip/studio/model/session_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "../support/fake_device.hpp"

namespace ropegrip::studio::model {
namespace {

namespace p = ropegrip::protocol;
using testing::synthetic_telemetry;
using testing::synthetic_truth;

TEST(SessionModel, KeepsEachFingersSeriesAndTheAverage) {
  SessionModel m;
  for (int k = 0; k < 200; ++k)
    m.add_telemetry(synthetic_telemetry(k), static_cast<std::uint16_t>(k));
  ASSERT_EQ(m.samples().size(), 200u);
  const Sample& s = m.samples()[150];
  EXPECT_NEAR(s.t_s, 0.150, 1e-12);
  EXPECT_EQ(s.sequence, 150);
  EXPECT_EQ(s.state, p::GripperState::kContact);
  const p::Telemetry t = synthetic_telemetry(150);
  double sum = 0.0;
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(s.fingers[i].force_n, t.fingers[i].force_n);
    EXPECT_EQ(s.fingers[i].node, t.fingers[i].node);
    EXPECT_TRUE(std::isnan(s.fingers[i].reference_force_n));
    sum += t.fingers[i].force_n;
  }
  EXPECT_DOUBLE_EQ(s.average_n, sum / 3.0);
  EXPECT_TRUE(std::isnan(s.actual_average_n));
  EXPECT_TRUE(std::isnan(s.relative_error_pct));
  EXPECT_FALSE(m.has_actual());
}

TEST(SessionModel, ScoresTheAverageAgainstTheActualForce) {
  SessionModel m;
  for (int k = 0; k < 300; ++k) {
    const p::Telemetry t = synthetic_telemetry(k);
    m.add_telemetry(t);
    m.add_plant_truth(synthetic_truth(t));
  }
  EXPECT_TRUE(m.has_actual());
  EXPECT_EQ(m.counters().truths, 300u);
  const Sample& s = m.samples()[250];
  ASSERT_TRUE(s.has_truth);
  // The synthetic reference reads 2 % above the estimate.
  EXPECT_NEAR(s.actual_average_n, 1.02 * s.average_n, 1e-5);
  EXPECT_NEAR(s.relative_error_pct, 100.0 * (1.0 / 1.02 - 1.0), 1e-3);
  // Before any force (below 0.5 N and 5 % of the peak) there is no error to score.
  EXPECT_TRUE(std::isnan(m.samples()[50].relative_error_pct));
  // A plant_truth for no telemetry is counted, not attached.
  p::PlantTruth stray = synthetic_truth(synthetic_telemetry(7));
  m.add_plant_truth(stray);
  EXPECT_EQ(m.counters().unmatched_truth, 1u);
}

TEST(SessionModel, LogsStateChangesAndEvents) {
  SessionModel m;
  for (int k = 0; k < 120; ++k) m.add_telemetry(synthetic_telemetry(k));
  p::Event e;
  e.kind = p::EventKind::kFault;
  e.finger = p::kNoFinger;
  e.code = 4;
  e.time_us = 110500;
  m.add_event(e);
  ASSERT_EQ(m.log().size(), 3u);
  EXPECT_EQ(m.log()[0].text, "state closing");
  EXPECT_EQ(m.log()[1].text, "closing → contact");
  EXPECT_NEAR(m.log()[1].t_s, 0.100, 1e-12);
  EXPECT_EQ(m.log()[2].text, "fault 4 (heartbeat lost)");
  EXPECT_NEAR(m.log()[2].t_s, 0.1105, 1e-9);
  e.kind = p::EventKind::kContact;
  e.finger = 1;
  EXPECT_EQ(describe_event(e), "contact, finger 2");
  // Every code the core sends has its name (gripper_core.hpp).
  e.kind = p::EventKind::kFault;
  e.finger = p::kNoFinger;
  for (std::uint16_t code = 1; code <= 8; ++code) {
    e.code = code;
    EXPECT_EQ(describe_event(e).find("unknown"), std::string::npos) << describe_event(e);
  }
  e.kind = p::EventKind::kLimit;
  for (std::uint16_t code = 0; code <= 2; ++code) {
    e.code = code;
    EXPECT_EQ(describe_event(e).find("unknown"), std::string::npos) << describe_event(e);
  }
}

TEST(SessionModel, FollowsTheDeviceClockAcrossItsWrapAndAReset) {
  SessionModel m;
  p::Telemetry t = synthetic_telemetry(0);
  t.time_us = 0xFFFFFC18u;  // 1 ms before the wrap
  m.add_telemetry(t);
  t.time_us = 0x000003E8u;  // 1 ms after it
  m.add_telemetry(t);
  EXPECT_NEAR(m.last_time_s(), 0.002, 1e-12);
  t.time_us = 5;  // backwards: the device reset
  m.add_telemetry(t);
  EXPECT_EQ(m.counters().clock_restarts, 1u);
  t.time_us = 1005;
  m.add_telemetry(t);
  EXPECT_NEAR(m.last_time_s(), 0.003, 1e-12);
}

TEST(SessionModel, BoundsMemoryToTheWindow) {
  ModelOptions o;
  o.window_s = 2.0;
  SessionModel m(o);
  std::size_t peak_bytes = 0;
  for (int k = 0; k < 20000; ++k) {  // 20 s at 1 kHz
    p::Telemetry t = synthetic_telemetry(k % 500);
    t.time_us = 1000u * static_cast<std::uint32_t>(k);
    m.add_telemetry(t);
    m.add_plant_truth(synthetic_truth(t));
    if (k > 5000) peak_bytes = std::max(peak_bytes, m.memory_bytes());
  }
  EXPECT_LE(m.samples().size(), 2001u);
  EXPECT_NEAR(m.last_time_s() - m.first_time_s(), 2.0, 1e-9);
  EXPECT_EQ(m.counters().telemetry, 20000u);
  EXPECT_EQ(m.counters().trimmed, 20000u - m.samples().size());
  EXPECT_LE(peak_bytes, m.memory_bytes() + 4096);
  // A smaller cap on the count applies at once.
  o.max_samples = 100;
  m.set_options(o);
  EXPECT_EQ(m.samples().size(), 100u);
  m.clear();
  EXPECT_TRUE(m.empty());
  EXPECT_EQ(m.counters().telemetry, 0u);
}

TEST(SessionModel, DescribesTheObjectFromTheFingersEstimates) {
  SessionModel m;
  p::Telemetry t = synthetic_telemetry(150);
  for (p::FingerTelemetry& f : t.fingers) {
    f.contact = 1;
    f.flags = 0;
  }
  m.add_telemetry(t);
  EXPECT_EQ(describe_object(m.samples().back()), "–");  // none estimated yet
  // 0.2 mm/N (5 N/mm) on two fingers, the third without an estimate.
  for (int i = 0; i < 2; ++i) {
    t.fingers[static_cast<std::size_t>(i)].flags = p::kFingerFlagObject;
    t.fingers[static_cast<std::size_t>(i)].object_compliance_mm_per_n = 0.2f;
    t.fingers[static_cast<std::size_t>(i)].object_sigma_mm_per_n = 0.02f;
  }
  t.time_us += 1000;
  m.add_telemetry(t);
  EXPECT_EQ(m.samples().back().fingers[0].object_compliance_mm_per_n, 0.2f);
  // ± the whole standard error: √(0.0141² + 0.015² + (0.08 · 0.2)²) = 0.026.
  EXPECT_EQ(describe_object(m.samples().back()), "5.00 N/mm ± 13 %");
  // Rigid: a compliance within its noise of zero.
  for (int i = 0; i < 2; ++i) {
    t.fingers[static_cast<std::size_t>(i)].object_compliance_mm_per_n = 0.001f;
    t.fingers[static_cast<std::size_t>(i)].object_sigma_mm_per_n = 0.004f;
  }
  t.time_us += 1000;
  m.add_telemetry(t);
  // At most 0.001 + 2 · 0.0153 mm/N of give: stiffer than 32 N/mm.
  EXPECT_EQ(describe_object(m.samples().back()), "rigid (stiffer than 32 N/mm)");
  // Clearly above its own scatter (0.009 ± 0.0035, as a CI run read a rigid
  // object) but not above the model's error: still rigid.
  for (int i = 0; i < 2; ++i) {
    t.fingers[static_cast<std::size_t>(i)].object_compliance_mm_per_n = 0.009f;
    t.fingers[static_cast<std::size_t>(i)].object_sigma_mm_per_n = 0.005f;
  }
  t.time_us += 1000;
  m.add_telemetry(t);
  EXPECT_EQ(describe_object(m.samples().back()), "rigid (stiffer than 25 N/mm)");
  // A finger out of contact does not count.
  t.fingers[0].contact = 0;
  t.fingers[1].contact = 0;
  t.time_us += 1000;
  m.add_telemetry(t);
  EXPECT_EQ(describe_object(m.samples().back()), "–");
}

}  // namespace
}  // namespace ropegrip::studio::model
