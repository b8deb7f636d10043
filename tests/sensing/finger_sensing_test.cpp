// The sensing update on synthetic signals from hand-made tables: detection
// timing and robustness, the three grasp moments, the location fit and the
// force, wrapped ADC codes and the drive's backlash.
#include "ropegrip/sensing/finger_sensing.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "synthetic_tables.hpp"

namespace ropegrip::sensing {
namespace {

using testing::kAnglePerMm;
using testing::kCountsPerN;
using testing::kSlope;
using testing::synthetic_tables;

// A stream: the drive closes at `steps_per_tick` after `still` ticks; the
// object is touched at finger angle `contact_rad`; signal slope as column j.
struct Stream {
  int still = 300;
  int steps_per_tick = 4;
  float contact_rad = 0.05f;
  float slope = kSlope[1];
  float noise = 0.5f;
  float offset = 2048.3f;
  int stop_after = -1;  // tick at which the drive stops (−1: never)
  std::uint32_t seed = 7;
};

struct StreamRun {
  std::vector<FingerReadout> readouts;
  std::vector<float> true_counts;
  std::vector<float> angle;
  int onset_tick = -1;
};

// `after`, if given, sees the finger after each update (its tick and state).
StreamRun feed(const SensingTables& t, const Stream& s, int ticks,
               const std::function<void(int, const FingerSensing&)>& after = {}) {
  std::mt19937 rng(s.seed);
  std::normal_distribution<float> noise(0.0f, 1.0f);
  DriveTracker drive;
  FingerSensing finger;
  StreamRun r;
  std::int32_t microsteps = 0;
  for (int k = 0; k < ticks; ++k) {
    if (k >= s.still && (s.stop_after < 0 || k < s.stop_after)) microsteps += s.steps_per_tick;
    drive.update(t, microsteps);
    const float turn = drive.finger_angle_rad() - s.contact_rad;
    const float counts = turn > 0.0f ? s.slope * turn : 0.0f;
    if (counts > 0.0f && r.onset_tick < 0) r.onset_tick = k;
    float code = std::round(s.offset + counts + s.noise * noise(rng));
    code = std::fmod(code, 4096.0f);
    if (code < 0.0f) code += 4096.0f;
    r.readouts.push_back(finger.update(t, drive, static_cast<std::uint16_t>(code),
                                       static_cast<std::uint32_t>(k) * 1000u));
    if (after) after(k, finger);
    r.true_counts.push_back(counts);
    r.angle.push_back(drive.finger_angle_rad());
  }
  return r;
}

// The stream's code at tick k without its noise, the drive moved on first:
// what GripperSensing's tests feed all three fingers.
std::uint16_t noiseless_code(const SensingTables& t, const Stream& s, int k, DriveTracker* drive,
                             std::int32_t* microsteps) {
  if (k >= s.still && (s.stop_after < 0 || k < s.stop_after)) *microsteps += s.steps_per_tick;
  drive->update(t, *microsteps);
  const float turn = drive->finger_angle_rad() - s.contact_rad;
  const float counts = turn > 0.0f ? s.slope * turn : 0.0f;
  return static_cast<std::uint16_t>(std::round(s.offset + counts));
}

int first_contact(const StreamRun& r) {
  for (size_t k = 0; k < r.readouts.size(); ++k)
    if (r.readouts[k].contact) return static_cast<int>(k);
  return -1;
}

// While the position holds the drive does no work; tables prepared anew
// (the public prepare()) are used at the next update all the same (a
// review: the angle stayed the old tables').
TEST(DriveTracker, NewTablesTakeEffectAtAHeldPosition) {
  const SensingTables t1 = synthetic_tables();
  SensingTables t2 = t1;
  t2.microsteps_per_mm *= 0.5f;
  DriveTracker held, fresh;
  held.update(t1, 0);
  held.update(t1, 1200);
  held.update(t1, 1200);
  EXPECT_FALSE(held.moving());
  held.prepare(t2);
  held.update(t2, 1200);
  fresh.update(t2, 0);
  fresh.update(t2, 1200);
  EXPECT_GT(held.finger_angle_rad(), 0.0f);
  EXPECT_EQ(held.finger_angle_units(), fresh.finger_angle_units());
  EXPECT_FALSE(held.moving());
}

TEST(DriveTracker, TakesUpThePlayBeforeTheFingerTurns) {
  const SensingTables t = synthetic_tables();
  DriveTracker d;
  d.update(t, 0);
  EXPECT_FALSE(d.moving());
  d.update(t, 19);  // 0.0475 mm: inside the 0.05 mm play
  EXPECT_TRUE(d.moving());
  EXPECT_FLOAT_EQ(d.finger_angle_rad(), 0.0f);
  d.update(t, 400 + 20);  // 1.05 mm: 1 mm past the play
  EXPECT_NEAR(d.finger_angle_rad(), kAnglePerMm * 1.0f, 1e-6f);
  d.update(t, 400);  // reversing: the play opens first, the links stay
  EXPECT_NEAR(d.finger_angle_rad(), kAnglePerMm * 1.0f, 1e-6f);
  d.update(t, 0);
  EXPECT_NEAR(d.finger_angle_rad(), 0.0f, 1e-6f);
}

TEST(FingerSensing, NoFalseContactInLongFreeMotion) {
  const SensingTables t = synthetic_tables();
  Stream s;
  s.contact_rad = 10.0f;  // never touched
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    s.seed = seed;
    const StreamRun r = feed(t, s, 20000);
    EXPECT_EQ(first_contact(r), -1) << "seed " << seed;
    EXPECT_EQ(r.readouts.back().moment, GraspMoment::kApproach);
  }
}

TEST(FingerSensing, DetectsContactSoonAfterTheSignalPassesTheThreshold) {
  const SensingTables t = synthetic_tables();
  Stream s;
  const StreamRun r = feed(t, s, 1500);
  ASSERT_GT(r.onset_tick, 0);
  const int detected = first_contact(r);
  ASSERT_GT(detected, r.onset_tick);
  // The signal needs threshold / (slope · turn per tick) ticks, then three
  // readings in a row; noise may add or take a few.
  const float per_tick = s.slope * kAnglePerMm * s.steps_per_tick / t.microsteps_per_mm;
  const float expected = static_cast<float>(r.onset_tick) + 3.0f / per_tick + 2.0f;
  EXPECT_NEAR(static_cast<float>(detected), expected, 12.0f);
  EXPECT_EQ(r.readouts[static_cast<size_t>(detected)].moment, GraspMoment::kContact);
  EXPECT_EQ(r.readouts[300].moment, GraspMoment::kApproach);
  EXPECT_EQ(r.readouts[100].moment, GraspMoment::kInitial);
}

TEST(FingerSensing, ABacklashJoltOrOneNoisyReadingDoesNotStartAContact) {
  const SensingTables t = synthetic_tables();
  DriveTracker drive;
  FingerSensing f;
  for (int k = 0; k < 400; ++k) {
    drive.update(t, k < 200 ? 0 : 4 * (k - 200));
    // Isolated spikes of 10 counts every 50 readings.
    const std::uint16_t code = (k > 200 && k % 50 == 0) ? 2058 : 2048;
    f.update(t, drive, code, static_cast<std::uint32_t>(k) * 1000u);
    EXPECT_FALSE(f.readout().contact) << "reading " << k;
  }
}

TEST(FingerSensing, LocatesTheColumnAndEstimatesTheForce) {
  const SensingTables t = synthetic_tables();
  for (int j = 0; j < 3; ++j) {
    Stream s;
    s.slope = kSlope[j];
    s.seed = 11u + static_cast<std::uint32_t>(j);
    // Turn far enough to reach the top level.
    const StreamRun r = feed(t, s, 300 + 1400);
    const FingerReadout& end = r.readouts.back();
    ASSERT_TRUE(end.contact) << "column " << j;
    EXPECT_EQ(end.model.flags & kFlagLocationPending, 0) << "column " << j;
    EXPECT_NEAR(end.model.first_contact_s_mm, t.column_s_mm[j], 2.0f) << "column " << j;
    const float truth_n = r.true_counts.back() / kCountsPerN[j];
    if (r.true_counts.back() < t.level_counts[t.level_count - 1]) {
      EXPECT_NEAR(end.model.force_n, truth_n, 0.02f * truth_n) << "column " << j;
    }
    EXPECT_GT(end.model.confidence, 0.2f) << "column " << j;
    EXPECT_EQ(end.model.node_id, t.nodes[j].node_id);
  }
}

TEST(FingerSensing, PaperMethodWaitsForTheTopToTurnThenReadsEq6AtItsNode) {
  const SensingTables t = synthetic_tables();
  Stream s;
  const StreamRun r = feed(t, s, 1500);
  const int detected = first_contact(r);
  ASSERT_GT(detected, 0);
  // Just after contact the top has barely turned: the prior node, flagged.
  const FingerReadout& early = r.readouts[static_cast<size_t>(detected)];
  EXPECT_NE(early.paper.flags & kFlagLocationPending, 0);
  EXPECT_EQ(early.paper.node_id, t.nodes[t.prior_node_index].node_id);
  const FingerReadout& end = r.readouts.back();
  EXPECT_EQ(end.paper.flags & kFlagLocationPending, 0);
  const int i = end.paper.node_id - t.nodes[0].node_id;
  ASSERT_GE(i, 0);
  ASSERT_LT(i, t.node_count);
  // F = k_i9 · s_i9 with s_i9 the tip displacement the rope implies (Eq. 6).
  const float rope_mm = end.rope_counts() / t.counts_per_rope_mm;
  const float force = rope_mm / t.nodes[i].rope_mm_per_n;
  EXPECT_NEAR(end.paper.force_n, t.nodes[i].k_i9_n_per_mm * force * t.nodes[i].tip_dx_mm_per_n,
              1e-4f * force);
  EXPECT_FLOAT_EQ(end.paper.position_s_mm, t.nodes[i].s_mm);
}

// The paper method refreshes a few nodes a tick in turn (docs/sensing.md
// §3): once the signal holds, its node and confidence are those of the
// exhaustive search over all twelve, in double precision.
// Twelve paper nodes with different responses (the synthetic tables have three).
SensingTables twelve_node_tables() {
  SensingTables t = synthetic_tables();
  t.node_count = 12;
  for (int i = 0; i < t.node_count; ++i) {
    PaperNode& n = t.nodes[i];
    const float f = static_cast<float>(i);
    n.node_id = static_cast<std::int16_t>(11 + i);
    n.s_mm = 10.0f + 8.0f * f;
    n.distance_to_tip_mm = n.s_mm;
    n.k_i9_n_per_mm = 2.0f + 0.5f * f;
    n.rope_mm_per_n = (12.0f - 0.4f * f) / t.counts_per_rope_mm;
    n.tip_dx_mm_per_n = 0.6f / n.k_i9_n_per_mm;
    n.tip_dy_mm_per_n = -0.1f / n.k_i9_n_per_mm;
    n.tip_rotation_rad_per_n = -0.004f - 0.0004f * f;
  }
  t.prior_node_index = 5;
  return t;
}

// The exhaustive paper-method search in double precision (docs/sensing.md
// §3): the node whose FD matches its own distance best, or -1 if no node has
// a press and a turned top; *mismatch its |FD − distance|.
int exhaustive_paper_node(const SensingTables& t, const FingerReadout& r, double* mismatch) {
  const double rope_mm = r.rope_counts() / t.counts_per_rope_mm;
  const double turn = r.turn_since_contact_rad();
  const double wx = (1.0 - std::cos(turn)) * t.tip_x_mm + std::sin(turn) * t.tip_y_mm;
  const double wy = (1.0 - std::cos(turn)) * t.tip_y_mm - std::sin(turn) * t.tip_x_mm;
  int best = -1;
  double best_m = 1e30;
  for (int i = 0; i < t.node_count; ++i) {
    const PaperNode& n = t.nodes[i];
    const double force = rope_mm / n.rope_mm_per_n;
    const double top = std::fabs(force * n.tip_rotation_rad_per_n - turn);
    if (!(force > 0.0) || top < 0.3 * 3.14159265358979 / 180.0) continue;
    const double chord = std::hypot(wx + force * n.tip_dx_mm_per_n, wy + force * n.tip_dy_mm_per_n);
    const double m = std::fabs(chord / (2.0 * std::sin(0.5 * top)) - n.distance_to_tip_mm);
    if (m < best_m) {
      best_m = m;
      best = i;
    }
  }
  if (mismatch != nullptr) *mismatch = best_m;
  return best;
}

TEST(FingerSensing, PaperMethodsNodeIsTheExhaustiveChoiceOnceTheSignalHolds) {
  const SensingTables t = twelve_node_tables();
  for (float slope : {600.0f, 1500.0f, 4000.0f}) {
    Stream s;
    s.noise = 0.0f;
    s.slope = slope;
    s.stop_after = 1300;
    const StreamRun r = feed(t, s, 1360);
    const FingerReadout& end = r.readouts.back();
    ASSERT_TRUE(end.contact) << slope;
    double best_m = 0.0;
    const int best = exhaustive_paper_node(t, end, &best_m);
    ASSERT_GE(best, 0) << slope;
    EXPECT_EQ(end.paper.flags & kFlagLocationPending, 0) << slope;
    EXPECT_EQ(end.paper.node_id, t.nodes[best].node_id) << slope;
    const double spacing = (t.nodes[11].s_mm - t.nodes[0].s_mm) / 11.0;
    EXPECT_NEAR(end.paper.confidence, std::exp(-best_m / spacing), 1e-4) << slope;
  }
}

}  // namespace

struct FingerSensingTestAccess {
  static int paper_best(const FingerSensing& f) { return f.paper_best_; }
  static std::uint32_t paper_mismatch(const FingerSensing& f, int i) {
    return f.paper_mismatch_[i];
  }
  // The model method's nearest node to s (2^-16 mm), walked from node `from`.
  static int nearest_node(const SensingTables& t, std::int32_t s, int from) {
    FingerSensing::Derived d;
    d.prepare(t);
    return FingerSensing::nearest_node_units(t, d, s, from);
  }
};

namespace {

// The node with the least stored mismatch, the lowest index of equals (−1: none).
int scanned_paper_best(const FingerSensing& f, int count) {
  int best = -1;
  std::uint32_t least = 0xFFFFFFFFu;
  for (int i = 0; i < count; ++i) {
    if (FingerSensingTestAccess::paper_mismatch(f, i) < least) {
      least = FingerSensingTestAccess::paper_mismatch(f, i);
      best = i;
    }
  }
  return best;
}

// The nearest node by the midpoints, from any node the last tick had: the
// least |s − s_i| over all nodes, the lower node of two as near.
TEST(FingerSensing, ModelNodeIsTheNearestFromAnyStart) {
  const SensingTables t = twelve_node_tables();
  std::int32_t node_s[kMaxContactNodes] = {};
  for (int i = 0; i < t.node_count; ++i) node_s[i] = fixed::to_fixed(t.nodes[i].s_mm, 16);
  int ties = 0;
  for (std::int32_t s = node_s[0] - (1 << 20); s < node_s[t.node_count - 1] + (1 << 20);
       s += 4099) {
    for (const std::int32_t probe : {s, (node_s[3] + node_s[4]) / 2 + (s & 1)}) {
      int best = 0;
      for (int i = 1; i < t.node_count; ++i)
        if (std::abs(static_cast<std::int64_t>(node_s[i]) - probe) <
            std::abs(static_cast<std::int64_t>(node_s[best]) - probe))
          best = i;
      if (probe == (node_s[3] + node_s[4]) / 2 && (node_s[3] + node_s[4]) % 2 == 0) ++ties;
      for (int from = -1; from <= t.node_count; ++from)
        ASSERT_EQ(FingerSensingTestAccess::nearest_node(t, probe, from), best)
            << "s " << probe << " from " << from;
    }
  }
  EXPECT_GT(ties, 0);
}

// Tables with fewer nodes in the middle of a contact (a review: the best
// node stayed one past the new count): the best is looked for again.
TEST(FingerSensing, PaperMethodsBestNodeFollowsFewerNodes) {
  const SensingTables t = twelve_node_tables();
  SensingTables fewer = t;
  fewer.node_count = 3;
  fewer.prior_node_index = 1;
  DriveTracker drive;
  FingerSensing finger;
  std::int32_t microsteps = 0;
  bool switched = false;
  for (int k = 0; k < 1400; ++k) {
    if (k >= 300) microsteps += 4;
    const SensingTables& now = switched ? fewer : t;
    drive.update(now, microsteps);
    const float turn = drive.finger_angle_rad() - 0.05f;
    const auto code =
        static_cast<std::uint16_t>(std::lround(2048.3f + (turn > 0.0f ? 1500.0f * turn : 0.0f)));
    finger.update(now, drive, code, static_cast<std::uint32_t>(k) * 1000u);
    if (!switched && FingerSensingTestAccess::paper_best(finger) >= fewer.node_count) {
      switched = true;
      continue;
    }
    if (switched) {
      ASSERT_LT(FingerSensingTestAccess::paper_best(finger), fewer.node_count) << k;
    }
  }
  EXPECT_TRUE(switched);
}

// The best node is kept up through the refreshed node alone (a scan only
// when the best one got worse): on every tick it is the scan's, also while
// noise moves the mismatches and the best node changes.
TEST(FingerSensing, PaperMethodsBestNodeIsTheScansOnEveryTick) {
  const SensingTables t = twelve_node_tables();
  for (float noise : {0.5f, 3.0f}) {
    Stream s;
    s.noise = noise;
    s.slope = 1500.0f;
    s.stop_after = 1300;
    s.seed = 11;
    int changes = 0, worsened = 0;
    int last_best = -1;
    std::uint32_t last_mismatch = 0;  // the last best node's, when it was best
    feed(t, s, 1600, [&](int k, const FingerSensing& finger) {
      if (!finger.readout().contact) return;
      const int best = FingerSensingTestAccess::paper_best(finger);
      ASSERT_EQ(best, scanned_paper_best(finger, t.node_count))
          << "noise " << noise << " tick " << k;
      if (last_best >= 0 &&
          FingerSensingTestAccess::paper_mismatch(finger, last_best) > last_mismatch)
        ++worsened;
      if (best != last_best) ++changes;
      last_best = best;
      last_mismatch = best >= 0 ? FingerSensingTestAccess::paper_mismatch(finger, best) : 0u;
    });
    EXPECT_GT(changes, 3) << noise;
    EXPECT_GT(worsened, 10) << noise;
  }
}

// While the drive closes, the first node the refresh reaches with a turned
// top is no decision on its own: the node stays pending until every node
// has been looked at since (docs/sensing.md §3), then follows the search.
TEST(FingerSensing, PaperMethodDecidesOnlyOnceEveryNodeIsLookedAt) {
  const SensingTables t = twelve_node_tables();
  Stream s;
  s.noise = 0.0f;
  s.slope = 1500.0f;
  const StreamRun r = feed(t, s, 1300);
  int candidate = -1, decided = -1;  // the first tick with a candidate node; decided
  for (size_t k = 0; k < r.readouts.size(); ++k) {
    const FingerReadout& o = r.readouts[k];
    if (!o.contact) continue;
    if (candidate < 0 && exhaustive_paper_node(t, o, nullptr) >= 0) candidate = static_cast<int>(k);
    if (decided < 0 && (o.paper.flags & kFlagLocationPending) == 0) decided = static_cast<int>(k);
  }
  ASSERT_GE(candidate, 0);
  ASSERT_GE(decided, 0);
  EXPECT_GE(decided - candidate, t.node_count - 1);
  EXPECT_LE(decided - candidate, 2 * t.node_count);
  // Until then, the prior node.
  for (int k = candidate; k < decided; ++k)
    EXPECT_EQ(r.readouts[static_cast<size_t>(k)].paper.node_id, t.nodes[t.prior_node_index].node_id)
        << k;
}

TEST(FingerSensing, WrappedCodesGiveTheSameEstimateAsUnwrapped) {
  const SensingTables t = synthetic_tables();
  Stream plain;
  plain.noise = 0.0f;
  Stream wrapped = plain;
  wrapped.offset = 4090.3f;  // the signal runs through 4095 → 0
  const StreamRun a = feed(t, plain, 1200);
  const StreamRun b = feed(t, wrapped, 1200);
  ASSERT_TRUE(a.readouts.back().contact);
  ASSERT_TRUE(b.readouts.back().contact);
  EXPECT_FLOAT_EQ(a.readouts.back().model.force_n, b.readouts.back().model.force_n);
  EXPECT_FLOAT_EQ(a.readouts.back().rope_counts(), b.readouts.back().rope_counts());
}

TEST(FingerSensing, CompletionWhenTheDriveHoldsAndAgainWhenItMoves) {
  const SensingTables t = synthetic_tables();
  Stream s;
  s.stop_after = 1000;
  const StreamRun r = feed(t, s, 1200);
  EXPECT_EQ(r.readouts[999].moment, GraspMoment::kContact);
  EXPECT_EQ(r.readouts[1000 + t.completion_readings - 2].moment, GraspMoment::kContact);
  EXPECT_EQ(r.readouts[1000 + t.completion_readings + 1].moment, GraspMoment::kComplete);
  EXPECT_GT(r.readouts.back().complete_time_us, 1000u * 1000u);
  // The held estimate settles: within the noise (0.1 count of ~15) once the window has passed.
  const float last = r.readouts.back().model.force_n;
  EXPECT_NEAR(r.readouts[1150].model.force_n, last, 0.02f * last);
}

TEST(FingerSensing, ReleaseEndsTheContact) {
  const SensingTables t = synthetic_tables();
  DriveTracker drive;
  FingerSensing f;
  std::int32_t steps = 0;
  for (int k = 0; k < 2400; ++k) {
    steps += k < 300 ? 0 : (k < 1100 ? 4 : -4);
    if (steps < 0) steps = 0;
    drive.update(t, steps);
    const float turn = drive.finger_angle_rad() - 0.05f;
    const float counts = turn > 0.0f ? kSlope[1] * turn : 0.0f;
    f.update(t, drive, static_cast<std::uint16_t>(std::lround(2048.0f + counts)),
             static_cast<std::uint32_t>(k) * 1000u);
    if (k == 1000) {
      EXPECT_TRUE(f.readout().contact);
    }
  }
  EXPECT_FALSE(f.readout().contact);
  EXPECT_EQ(f.readout().moment, GraspMoment::kApproach);
}

// Review findings (each once produced NaN, a flapping contact or a latched
// false location).
TEST(FingerSensing, ALevelNoNeighbouringPairReachesKeepsTheLastFit) {
  SensingTables t = synthetic_tables();
  t.column_levels[1] = 3;  // the middle column ends early: no pair has level 4
  ASSERT_EQ(check_tables(t).status, TablesStatus::kOk);
  const StreamRun r = feed(t, Stream{}, 1500);
  for (const FingerReadout& o : r.readouts) {
    ASSERT_TRUE(std::isfinite(o.model.force_n));
    ASSERT_TRUE(std::isfinite(o.model.position_s_mm));
    ASSERT_TRUE(std::isfinite(o.model.confidence));
  }
  EXPECT_TRUE(r.readouts.back().contact);
}

TEST(FingerSensing, ADepartureAgainstTheRopeSignIsNoContactAndDoesNotFlap) {
  const SensingTables t = synthetic_tables();
  DriveTracker drive;
  FingerSensing f;
  int starts = 0;
  bool was = false;
  for (int k = 0; k < 800; ++k) {
    drive.update(t, k < 200 ? 0 : 4 * (k - 200));
    const std::uint16_t code = k < 350 ? 2048 : 2038;  // −10 counts: an offset step
    f.update(t, drive, code, static_cast<std::uint32_t>(k) * 1000u);
    starts += (f.readout().contact && !was) ? 1 : 0;
    was = f.readout().contact;
  }
  EXPECT_EQ(starts, 0);
}

TEST(FingerSensing, CodesBeyondTheAdcRangeAreReducedModuloIt) {
  const SensingTables t = synthetic_tables();
  DriveTracker drive;
  FingerSensing a, b;
  for (int k = 0; k < 600; ++k) {
    drive.update(t, k < 200 ? 0 : 4 * (k - 200));
    const std::uint16_t code = static_cast<std::uint16_t>(100 + (k > 400 ? (k - 400) / 4 : 0));
    a.update(t, drive, code, static_cast<std::uint32_t>(k) * 1000u);
    b.update(t, drive, static_cast<std::uint16_t>(code + 4096 * 3),
             static_cast<std::uint32_t>(k) * 1000u);
  }
  EXPECT_FLOAT_EQ(a.readout().rope_counts(), b.readout().rope_counts());
  EXPECT_FLOAT_EQ(a.readout().model.force_n, b.readout().model.force_n);
}

TEST(FingerSensing, OneSpikeInContactDoesNotMoveTheLocation) {
  const SensingTables t = synthetic_tables();
  Stream s;
  s.noise = 0.0f;
  const StreamRun clean = feed(t, s, 1300);
  // The same stream with one reading 1500 counts off, mid-rise.
  std::mt19937 rng(s.seed);
  DriveTracker drive;
  FingerSensing f;
  std::int32_t microsteps = 0;
  for (int k = 0; k < 1300; ++k) {
    if (k >= s.still) microsteps += s.steps_per_tick;
    drive.update(t, microsteps);
    const float turn = drive.finger_angle_rad() - s.contact_rad;
    float code = std::round(s.offset + (turn > 0.0f ? s.slope * turn : 0.0f));
    if (k == 880) code += 1500.0f;
    f.update(t, drive, static_cast<std::uint16_t>(code), static_cast<std::uint32_t>(k) * 1000u);
  }
  EXPECT_NEAR(f.readout().model.first_contact_s_mm, clean.readouts.back().model.first_contact_s_mm,
              0.05f);
  EXPECT_NEAR(f.readout().model.force_n, clean.readouts.back().model.force_n,
              0.01f * clean.readouts.back().model.force_n);
}

TEST(FingerSensing, PastTheTableTheForceGrowsStraightAndIsFlagged) {
  const SensingTables t = synthetic_tables();
  Stream s;
  s.noise = 0.0f;
  s.slope = kSlope[2];
  const StreamRun r = feed(t, s, 3000);  // far past the top level
  const FingerReadout& end = r.readouts.back();
  ASSERT_GT(end.rope_counts(), 2.0f * t.level_counts[t.level_count - 1]);
  EXPECT_NE(end.model.flags & kFlagBeyondTable, 0);
  // Linear columns: straight extrapolation is exact here.
  EXPECT_NEAR(end.model.force_n, end.rope_counts() / kCountsPerN[2], 0.03f * end.model.force_n);
}

// Before the fit (fewer than two levels) the signal's slope picks the
// columns once it is known well enough (docs/sensing.md §4): on a stream of
// column 0 or 2, neither the prior, the last pending readings are that
// column's, where the mean over the columns reads 28 % low (column 0) or
// 44 % high (column 2).
TEST(FingerSensing, WhilePendingTheSlopeChoosesTheColumns) {
  const SensingTables t = synthetic_tables();
  for (int j : {0, 2}) {
    Stream s;
    s.noise = 0.0f;
    s.slope = kSlope[j];
    const StreamRun r = feed(t, s, 3000);
    const int detected = first_contact(r);
    ASSERT_GT(detected, 0);
    size_t end = static_cast<size_t>(detected);
    while (end < r.readouts.size() && (r.readouts[end].model.flags & kFlagLocationPending)) ++end;
    ASSERT_GT(end, static_cast<size_t>(detected) + 10) << "column " << j;
    for (size_t k = end - 5; k < end; ++k) {
      const FingerReadout& o = r.readouts[k];
      const float truth = o.rope_counts() / kCountsPerN[j];
      EXPECT_NEAR(o.model.force_n, truth, 0.03f * truth) << "column " << j << " tick " << k;
      EXPECT_NEAR(o.model.position_s_mm, t.column_s_mm[j] - 0.05f * o.rope_counts(), 1.0f)
          << "column " << j << " tick " << k;
    }
  }
}

// With noise the slope is uncertain for a while: the window holds more
// columns, and the force stays between the columns' readings.
TEST(FingerSensing, WhilePendingANoisySlopeWidensTheWindow) {
  const SensingTables t = synthetic_tables();
  Stream s;
  s.slope = kSlope[2];
  s.noise = 0.5f;
  const StreamRun r = feed(t, s, 3000);
  const int detected = first_contact(r);
  ASSERT_GT(detected, 0);
  for (size_t k = static_cast<size_t>(detected); k < r.readouts.size(); ++k) {
    const FingerReadout& o = r.readouts[k];
    if (!(o.model.flags & kFlagLocationPending)) break;
    // Between column 2's reading and column 0's (the stiffest per count).
    const float m = std::fabs(o.rope_counts());
    ASSERT_TRUE(std::isfinite(o.model.force_n));
    EXPECT_LE(o.model.force_n, 1.03f * m / kCountsPerN[0] + 0.01f) << "tick " << k;
    EXPECT_GE(o.model.force_n + 0.01f, 0.97f * m / kCountsPerN[2]) << "tick " << k;
  }
}

// One bad first reading (a conversion right after power-up) used to be the
// reference every later code wrapped against: the baseline swung by ±2048
// counts and a free finger "touched". Now the young baseline restarts.
TEST(FingerSensing, ABadFirstReadingDoesNotSpoilTheBaseline) {
  const SensingTables t = synthetic_tables();
  for (std::uint16_t first : {std::uint16_t{0}, std::uint16_t{4095}, std::uint16_t{1000}}) {
    std::mt19937 rng(3);
    std::normal_distribution<float> noise(0.0f, 0.5f);
    DriveTracker drive;
    FingerSensing finger;
    std::int32_t microsteps = 0;
    bool contact = false;
    float worst = 0.0f;
    for (int k = 0; k < 3000; ++k) {
      if (k >= 300) microsteps += 4;
      drive.update(t, microsteps);
      const std::uint16_t code =
          k == 0 ? first : static_cast<std::uint16_t>(std::lround(2048.0f + noise(rng)));
      const FingerReadout& o = finger.update(t, drive, code, static_cast<std::uint32_t>(k) * 1000u);
      contact = contact || o.contact;
      if (k > 0) worst = std::max(worst, std::fabs(o.rope_counts()));
    }
    EXPECT_FALSE(contact) << "first code " << first;
    EXPECT_LT(worst, 3.0f) << "first code " << first;
  }
}

// After the fit the read-out is one quadratic a level interval
// (prepare_readout): on tables whose force and position bend with the
// signal (the same for every column, so that the hypotheses' weights do not
// matter), it must read what the tables' own quadratic through the levels
// a … a+2 gives (quadratic_first: k − 1, or k − 2 at a column's last
// interval), and straight on past the last level.
TEST(FingerSensing, TheFittedReadOutIsTheTablesQuadraticInEveryInterval) {
  SensingTables t = synthetic_tables();
  const auto force_at = [](float m) { return 0.02f * std::pow(m, 1.4f); };             // N
  const auto position_at = [](float m) { return 60.0f - 0.03f * std::pow(m, 1.2f); };  // mm
  for (int j = 0; j < t.column_count; ++j) {
    for (int k = 0; k < t.level_count; ++k) {
      t.force[j][k] =
          static_cast<std::int16_t>(std::lround(force_at(t.level_counts[k]) / kForceScale));
      t.position[j][k] =
          static_cast<std::int16_t>(std::lround(position_at(t.level_counts[k]) / kPositionScale));
    }
  }
  ASSERT_EQ(check_tables(t).status, TablesStatus::kOk);
  const int levels = t.level_count;
  const auto tabulated = [&](const std::int16_t* v, float scale, float m) {
    const float* x = t.level_counts;
    int k = 0;
    while (k < levels && x[k] <= m) ++k;
    if (k == 0) return scale * v[0] * m / x[0];
    if (k == levels) {
      const float u = (m - x[levels - 2]) / (x[levels - 1] - x[levels - 2]);
      return scale * (v[levels - 2] + u * (v[levels - 1] - v[levels - 2]));
    }
    const int a = std::clamp(k - 1, 0, levels - 3);
    double sum = 0.0;
    for (int i = 0; i < 3; ++i) {
      double basis = 1.0;
      for (int l = 0; l < 3; ++l)
        if (l != i) basis *= (m - x[a + l]) / static_cast<double>(x[a + i] - x[a + l]);
      sum += basis * v[a + i];
    }
    return static_cast<float>(scale * sum);
  };
  Stream s;
  s.noise = 0.0f;
  s.slope = kSlope[1];
  const StreamRun r = feed(t, s, 3000);
  int checked = 0, last_interval = 0, beyond = 0;
  for (const FingerReadout& o : r.readouts) {
    if (!o.contact || (o.model.flags & kFlagLocationPending) != 0) continue;
    const float m = o.rope_counts();  // rope_sign = 1
    const float force = tabulated(t.force[0], kForceScale, m);
    // The read-out takes the signal in 1/256 count: up to the force's rise
    // over that step, and the quadratic's rounding.
    const float step = std::fabs(tabulated(t.force[0], kForceScale, m + 1.0f / 256.0f) - force);
    ASSERT_NEAR(o.model.force_n, force, step + 1e-4f * force + 1e-5f) << "signal " << m;
    const float position = tabulated(t.position[0], kPositionScale, m);
    const bool past = m >= t.level_counts[levels - 1];
    if (!past) {
      ASSERT_NEAR(o.model.position_s_mm, position, 2e-3f) << "signal " << m;
    }
    ++checked;
    last_interval += m >= t.level_counts[levels - 2] && !past ? 1 : 0;
    beyond += past ? 1 : 0;
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(last_interval, 20);  // the quadratic through k − 2 … k
  EXPECT_GT(beyond, 20);
}

// The free baseline is the readings' mean to 1/256 count: a running mean
// with truncated integer steps stopped moving once within n/256 count of
// the readings and drifted toward the midpoint of two codes.
TEST(FingerSensing, TheFreeBaselineIsTheReadingsMean) {
  const SensingTables t = synthetic_tables();
  for (const int period : {2, 3, 7}) {
    DriveTracker drive;
    FingerSensing finger;
    drive.update(t, 0);
    double sum = 0.0;
    float rope = 0.0f;
    std::uint16_t code = 0;
    for (int k = 0; k < t.baseline_readings; ++k) {
      code = static_cast<std::uint16_t>(k % period == 0 ? 1001 : 1000);  // mean 1000 + 1/period
      sum += code;
      rope = finger.update(t, drive, code, static_cast<std::uint32_t>(k) * 1000u).rope_counts();
    }
    const double mean = sum / t.baseline_readings;
    EXPECT_NEAR(rope, code - mean, 1.0 / 256.0) << "period " << period;
  }
}

// The force estimates saturate at the integers' ceiling (2048 N) and never
// wrap below zero, also when a finger's force scale is above one: a paper
// node that reads thousands of newtons per millimetre of rope did.
TEST(GripperSensing, ForcesBeyondTheCeilingSaturateAndStayPositive) {
  SensingTables t = synthetic_tables();
  for (int i = 0; i < t.node_count; ++i) t.nodes[i].k_i9_n_per_mm = 1e5f;
  for (float& c : t.finger_force_correction) c = 0.5f;
  ASSERT_EQ(check_tables(t).status, TablesStatus::kOk);
  Stream s;
  s.slope = 4000.0f;
  GripperSensing g;
  std::int32_t microsteps = 0;
  DriveTracker drive;
  float largest = 0.0f;
  for (int k = 0; k < 1400; ++k) {
    const std::uint16_t code = noiseless_code(t, s, k, &drive, &microsteps);
    const std::uint16_t codes[kFingerCount] = {code, code, code};
    g.update(t, microsteps, codes, static_cast<std::uint32_t>(k) * 1000u);
    g.finish_background(t);
    for (int i = 0; i < kFingerCount; ++i) {
      ASSERT_GE(g.finger(i).paper.force_n, 0.0f) << "tick " << k;
      ASSERT_GE(g.finger(i).model.force_n, 0.0f) << "tick " << k;
      largest = std::max(largest, g.finger(i).paper.force_n);
    }
  }
  EXPECT_GT(largest, 2047.0f);  // the ceiling was reached
  EXPECT_LE(largest, 2048.0f);
}

// The paper method's hypotheses are refused past a quarter turn of the top:
// a node whose tip turns 3 rad a newton (tables can say so) made 2·sin(A/2)
// negative and the confidence exp(−mismatch) huge, up to infinite.
TEST(FingerSensing, ThePaperConfidenceStaysWithinZeroAndOne) {
  SensingTables t = synthetic_tables();
  for (int i = 0; i < t.node_count; ++i) t.nodes[i].tip_rotation_rad_per_n = -3.0f;
  ASSERT_EQ(check_tables(t).status, TablesStatus::kOk);
  Stream s;
  s.slope = kSlope[2];
  const StreamRun r = feed(t, s, 3000);
  for (const FingerReadout& o : r.readouts) {
    ASSERT_GE(o.paper.confidence, 0.0f);
    ASSERT_LE(o.paper.confidence, 1.0f);
  }
  // Far enough that force × 3 rad/N passes the quarter turn.
  ASSERT_GT(r.readouts.back().rope_counts() / kCountsPerN[0] * 3.0f, 1.6f);
}

// How far a read-out's force is from the mean force at its signal of the
// nearest run of neighbouring synthetic columns (their forces are linear in
// the signal), relative.
float window_mean_error(const FingerReadout& o) {
  float best = 1e9f;
  for (int first = 0; first < 3; ++first) {
    for (int end = first + 1; end <= 3; ++end) {
      float per_count = 0.0f;
      for (int j = first; j < end; ++j) per_count += 1.0f / kCountsPerN[j];
      const float want = o.rope_counts() * per_count / static_cast<float>(end - first);
      best = std::min(best, std::fabs(o.model.force_n - want) / want);
    }
  }
  return best;
}

// Before the fit the force is the mean of the columns in the onset window
// at the signal (in integers: the interval's weights, docs/sensing.md §4
// item 4). The synthetic columns' forces are linear in the signal, so the
// mean is the signal times the mean of their newtons per count, for the
// columns of some run of neighbours; on every interval, the second and
// third as well as the first.
TEST(FingerSensing, BeforeTheFitTheForceIsTheWindowsMeanAtTheSignal) {
  const SensingTables t = synthetic_tables();
  Stream s;
  s.noise = 0.0f;
  StreamRun r = feed(t, s, 1500);
  // And a GripperSensing whose background never runs: its fits never come
  // in, so it reads before the fit on every interval, past those whose
  // weights are derived with the tables (kPendingIntervals).
  GripperSensing g;
  DriveTracker drive;
  std::int32_t microsteps = 0;
  for (int k = 0; k < 2500; ++k) {
    const std::uint16_t code = noiseless_code(t, s, k, &drive, &microsteps);
    const std::uint16_t codes[kFingerCount] = {code, code, code};
    g.update(t, microsteps, codes, static_cast<std::uint32_t>(k) * 1000u);
    r.readouts.push_back(g.finger(0));
  }
  int checked = 0, past_first_level = 0, past_derived = 0;
  for (const FingerReadout& o : r.readouts) {
    if (!o.contact || (o.model.flags & kFlagLocationPending) == 0) continue;
    ASSERT_LT(window_mean_error(o), 0.01f)
        << "signal " << o.rope_counts() << " force " << o.model.force_n;
    ++checked;
    past_first_level += o.rope_counts() > t.level_counts[0] ? 1 : 0;
    past_derived += o.rope_counts() > t.level_counts[kPendingIntervals] ? 1 : 0;
  }
  EXPECT_GT(checked, 20);
  EXPECT_GT(past_first_level, 5);
  EXPECT_GT(past_derived, 100);
}

// The synthetic tables on other levels (the columns' values recomputed).
SensingTables synthetic_tables_on_levels(const std::vector<float>& levels) {
  SensingTables t = synthetic_tables();
  t.level_count = static_cast<int>(levels.size());
  for (int k = 0; k < t.level_count; ++k) t.level_counts[k] = levels[static_cast<size_t>(k)];
  testing::fill_synthetic_columns(t);
  return t;
}

// Unevenly spaced levels (a gap 60 times the one before, as check_tables
// allows up to 64): the Lagrange weights reach ±15, and the read-out before
// the fit is still the window's mean at the signal on every interval.
TEST(FingerSensing, BeforeTheFitUnevenLevelsReadTheWindowsMean) {
  const SensingTables t =
      synthetic_tables_on_levels({4.0f, 4.1f, 10.1f, 13.1f, 17.0f, 23.0f, 31.0f, 43.0f});
  ASSERT_EQ(check_tables(t).status, TablesStatus::kOk);
  Stream s;
  s.noise = 0.0f;
  GripperSensing g;  // no background: it reads before the fit throughout
  DriveTracker drive;
  std::int32_t microsteps = 0;
  int checked = 0;
  for (int k = 0; k < 2200; ++k) {
    const std::uint16_t code = noiseless_code(t, s, k, &drive, &microsteps);
    const std::uint16_t codes[kFingerCount] = {code, code, code};
    g.update(t, microsteps, codes, static_cast<std::uint32_t>(k) * 1000u);
    const FingerReadout& o = g.finger(0);
    if (!o.contact || o.rope_counts() < t.level_counts[0]) continue;
    ASSERT_LT(window_mean_error(o), 0.01f)
        << "signal " << o.rope_counts() << " force " << o.model.force_n;
    ++checked;
  }
  EXPECT_GT(checked, 500);
  EXPECT_GT(g.finger(0).rope_counts(), t.level_counts[t.level_count - 1]);
}

// One-level columns never fit (no pair reaches two levels): their force
// past the level is proportional to the signal, up to 256 times the level
// where the ratio saturates, and never falls as the signal rises (a
// review: it halved at 128 times the level).
TEST(FingerSensing, BeforeTheFitTheForceNeverFallsAsTheSignalRises) {
  SensingTables t = synthetic_tables();
  for (int j = 0; j < t.column_count; ++j) t.column_levels[j] = 1;
  t.detect_threshold_counts = 1.0f;
  Stream s;
  s.noise = 0.0f;
  s.slope = 8000.0f;  // counts a radian: past 256 times the level within the run
  s.offset = 100.3f;
  t.level_counts[0] = 4.5f;
  const StreamRun r = feed(t, s, 3300);
  float last = 0.0f;
  int rising = 0;
  for (const FingerReadout& o : r.readouts) {
    // Past the level the onset window has no column (none reaches a
    // second level): the force is the prior pair's.
    if (!o.contact || o.rope_counts() < 2.0f * t.level_counts[0]) continue;
    ASSERT_NE(o.model.flags & kFlagLocationPending, 0);
    // (The smoothed signal itself may step back by a few 10⁻⁵.)
    ASSERT_GE(o.model.force_n, last * (1.0f - 1e-4f)) << "signal " << o.rope_counts();
    last = o.model.force_n;
    rising += o.rope_counts() > 260.0f * t.level_counts[0] ? 1 : 0;
  }
  EXPECT_GT(rising, 50);
}

TEST(FingerSensing, WhilePendingThePositionIsTheNearestColumns) {
  SensingTables t = synthetic_tables();
  t.nodes[t.prior_node_index].s_mm = 30.0f;  // halfway between columns at 20 and 40 mm
  const StreamRun r = feed(t, Stream{}, 1500);
  const int detected = first_contact(r);
  ASSERT_GT(detected, 0);
  const FingerReadout& o = r.readouts[static_cast<size_t>(detected)];
  ASSERT_NE(o.model.flags & kFlagLocationPending, 0);
  EXPECT_GT(o.model.position_s_mm, 15.0f);
}

// How a test runs GripperSensing's background work after each update.
enum class Background {
  kAll,          // all of it, as the SIL and the QEMU image do
  kEverySecond,  // all of it, but only after every second update (within kFitLatencyUpdates)
  kOneStep,      // one step an update (a board far too busy): results come late
};

struct GripperRun {
  std::vector<std::array<FingerReadout, kFingerCount>> readouts;
  int jobs[4] = {};  // finished, by FitWork
  std::uint32_t late = 0;
};

}  // namespace

struct GripperSensingTestAccess {
  static void set_update_count(GripperSensing& g, std::uint32_t n) { g.updates_ = n; }
};

namespace {

GripperRun run_gripper(const SensingTables& t, const Stream& s, int ticks, Background mode,
                       int wrap_at = -1) {
  GripperSensing g;
  GripperRun r;
  std::int32_t microsteps = 0;
  DriveTracker drive;
  const auto step = [&] {
    const BackgroundStep b = g.background_step(t);
    if (b.finished) ++r.jobs[static_cast<int>(b.work)];
    return b.work != FitWork::kNone;
  };
  for (int k = 0; k < ticks; ++k) {
    const std::uint16_t code = noiseless_code(t, s, k, &drive, &microsteps);
    const std::uint16_t codes[kFingerCount] = {code, code, code};
    // The count started so that it wraps at update wrap_at: results come
    // due across it.
    if (k == 0 && wrap_at >= 0)
      GripperSensingTestAccess::set_update_count(g, 0u - static_cast<std::uint32_t>(wrap_at));
    g.update(t, microsteps, codes, static_cast<std::uint32_t>(k) * 1000u);
    if (mode == Background::kAll || (mode == Background::kEverySecond && k % 2 == 1)) {
      while (step()) {
      }
    } else if (mode == Background::kOneStep) {
      step();
    }
    r.readouts.push_back({g.finger(0), g.finger(1), g.finger(2)});
  }
  r.late = g.late_results();
  return r;
}

SensingTables tables_with_levers() {
  SensingTables t = synthetic_tables();
  for (int j = 0; j < t.column_count; ++j) {  // levers, so that the object fit runs
    t.column_lever_mm[j] = 60.0f;
    t.column_lever_mm_per_n[j] = 0.5f;
  }
  return t;
}

// Three fingers on the same stream cross every level in the same tick.
// GripperSensing runs their fits in the background, one at a time, and
// takes each result in kFitLatencyUpdates after it asked for it
// (docs/sensing.md §8): the fingers read what a lone finger (which fits in
// its update) reads, but for a few ticks at each level. Each finger is
// still updated exactly once a tick: its smoothed signal is the lone
// finger's at every tick.
TEST(GripperSensing, TheFitsRunInTheBackgroundAndReadAsALoneFingersDo) {
  const SensingTables t = tables_with_levers();
  Stream s;
  s.noise = 0.0f;
  s.stop_after = 1100;
  const StreamRun lone = feed(t, s, 1400);
  const GripperRun g = run_gripper(t, s, 1400, Background::kAll);
  // A finger whose fit is not in yet: its estimate's flags or its force
  // (more than 1 %) differ from the lone finger's.
  int late_ticks = 0;
  for (int k = 0; k < 1400; ++k) {
    const FingerReadout& ref = lone.readouts[static_cast<size_t>(k)];
    bool late = false;
    for (int i = 0; i < kFingerCount; ++i) {
      const FingerReadout& o = g.readouts[static_cast<size_t>(k)][static_cast<size_t>(i)];
      ASSERT_EQ(o.rope_counts(), ref.rope_counts()) << "tick " << k << " finger " << i;
      ASSERT_EQ(o.contact, ref.contact) << "tick " << k << " finger " << i;
      late = late || o.model.flags != ref.model.flags ||
             std::fabs(o.model.force_n - ref.model.force_n) > 0.01f * std::fabs(ref.model.force_n);
    }
    late_ticks += late ? 1 : 0;
  }
  // Each finger fits at its levels (a level or more each time), and sweeps
  // the pairs of columns at least once while holding.
  EXPECT_GE(g.jobs[static_cast<int>(FitWork::kLocationFit)], kFingerCount * 2);
  EXPECT_LE(g.jobs[static_cast<int>(FitWork::kLocationFit)], kFingerCount * (t.level_count - 1));
  EXPECT_GE(g.jobs[static_cast<int>(FitWork::kObjectSweep)], kFingerCount);
  EXPECT_EQ(g.late, 0u);
  // Only the ticks a fit is on its way, a few at each of the levels.
  // A tick is late only while a fit is on its way: the three fingers' fits
  // of one level queue, each kFitLatencyUpdates long, so at most that many
  // ticks a job (its read-out built for the signal's interval: built for
  // another, it would be later still).
  EXPECT_LE(late_ticks,
            static_cast<int>(kFitLatencyUpdates) * g.jobs[static_cast<int>(FitWork::kLocationFit)]);
  EXPECT_GT(late_ticks, 0) << "the fits should come in some updates after their level";
  const FingerReadout& last = lone.readouts.back();
  for (int i = 0; i < kFingerCount; ++i) {
    const FingerReadout& o = g.readouts.back()[static_cast<size_t>(i)];
    EXPECT_NEAR(o.model.force_n, last.model.force_n, 1e-3f * last.model.force_n) << i;
    EXPECT_NEAR(o.model.position_s_mm, last.model.position_s_mm, 0.01f) << i;
    // The same sweep on the same levels: the same estimate.
    ASSERT_GT(last.object.levels, 0);
    EXPECT_EQ(o.object.levels, last.object.levels) << i;
    EXPECT_EQ(o.object.compliance_mm_per_n, last.object.compliance_mm_per_n) << i;
  }
}

// Off (as the firmware runs it), the paper method leaves every model-method
// result as it is, bit for bit, and flags its own estimate as not made, at
// once. Turned on in mid-contact, it searches for its node afresh (pending
// at first, not a decision from before it was off) and finds the node the
// always-on run finds once the signal holds (docs/sensing.md §3).
TEST(GripperSensing, WithThePaperMethodOffTheModelMethodReadsTheSame) {
  SensingTables t = tables_with_levers();
  t.node_count = 3;
  Stream s;
  s.noise = 0.0f;
  s.stop_after = 1100;
  constexpr int kTicks = 1400;
  using Readouts = std::vector<std::array<FingerReadout, kFingerCount>>;
  // switches: (update, on) before that update; an update of −1 is before reset().
  const auto run = [&](const std::vector<std::pair<int, bool>>& switches) {
    GripperSensing g;
    const auto apply = [&](int k) {
      for (const auto& [at, on] : switches) {
        if (at != k) continue;
        g.run_paper_method(on);
        EXPECT_EQ(g.runs_paper_method(), on);
        for (int i = 0; i < kFingerCount; ++i) {  // at once, not at the next update
          const FingerReadout& o = g.finger(i);
          EXPECT_EQ(o.paper.force_n, 0.0f) << k;
          if (o.contact) {
            EXPECT_EQ(o.paper.flags, on ? kFlagLocationPending : kFlagNotEstimated) << k;
          }
        }
      }
    };
    apply(-1);
    g.reset(t);  // a setting: kept
    Readouts out;
    std::int32_t microsteps = 0;
    DriveTracker drive;
    for (int k = 0; k < kTicks; ++k) {
      apply(k);
      const std::uint16_t code = noiseless_code(t, s, k, &drive, &microsteps);
      const std::uint16_t codes[kFingerCount] = {code, code, code};
      g.update(t, microsteps, codes, static_cast<std::uint32_t>(k) * 1000u);
      g.finish_background(t);
      out.push_back({g.finger(0), g.finger(1), g.finger(2)});
    }
    EXPECT_TRUE(g.runs_paper_method());
    return out;
  };
  const Readouts on = run({});
  int first = -1;
  for (int k = 0; k < kTicks && first < 0; ++k)
    first = on[static_cast<size_t>(k)][0].contact ? k : -1;
  ASSERT_GT(first, 0);
  const int on_at = 1200, off_again = first + 100, on_again = first + 300;
  ASSERT_LT(on_again, on_at);
  ASSERT_TRUE(on[static_cast<size_t>(on_again - 1)][0].contact);
  const Readouts off_then_on = run({{-1, false}, {on_at, true}});
  const Readouts toggled = run({{off_again, false}, {on_again, true}});
  int in_contact = 0;
  for (int k = 0; k < kTicks; ++k) {
    for (int i = 0; i < kFingerCount; ++i) {
      const FingerReadout& a = on[static_cast<size_t>(k)][static_cast<size_t>(i)];
      for (const Readouts* other : {&off_then_on, &toggled}) {
        const FingerReadout& b = (*other)[static_cast<size_t>(k)][static_cast<size_t>(i)];
        ASSERT_EQ(a.contact, b.contact) << k;
        ASSERT_EQ(a.moment, b.moment) << k;
        ASSERT_EQ(a.rope_q14, b.rope_q14) << k;
        ASSERT_EQ(a.model.force_n, b.model.force_n) << k;
        ASSERT_EQ(a.model.position_s_mm, b.model.position_s_mm) << k;
        ASSERT_EQ(a.model.first_contact_s_mm, b.model.first_contact_s_mm) << k;
        ASSERT_EQ(a.model.node_id, b.model.node_id) << k;
        ASSERT_EQ(a.model.confidence, b.model.confidence) << k;
        ASSERT_EQ(a.model.flags, b.model.flags) << k;
        ASSERT_EQ(a.object.levels, b.object.levels) << k;
        ASSERT_EQ(a.object.compliance_mm_per_n, b.object.compliance_mm_per_n) << k;
      }
      if (!a.contact) continue;
      ASSERT_EQ(a.paper.flags & kFlagNotEstimated, 0) << k;
      const FingerReadout& b = off_then_on[static_cast<size_t>(k)][static_cast<size_t>(i)];
      const FingerReadout& c = toggled[static_cast<size_t>(k)][static_cast<size_t>(i)];
      if (k < on_at) {
        ++in_contact;
        ASSERT_EQ(b.paper.flags, kFlagNotEstimated) << k;
        ASSERT_EQ(b.paper.force_n, 0.0f) << k;
        ASSERT_EQ(b.paper.node_id, 0) << k;
      }
      if (k >= off_again && k < on_again) {
        ASSERT_EQ(c.paper.flags, kFlagNotEstimated) << k;
      }
      // A fresh search: every node refreshed (one finger an update) before a node is taken.
      if (k >= on_again && k < on_again + 3 * (t.node_count - 1)) {
        ASSERT_NE(c.paper.flags & kFlagLocationPending, 0) << k << " finger " << i;
      }
    }
  }
  EXPECT_GT(in_contact, 300);
  ASSERT_EQ(on[static_cast<size_t>(on_again)][0].paper.flags, kFlagNone)
      << "the always-on run had decided by then";
  for (const Readouts* other : {&off_then_on, &toggled}) {
    const FingerReadout& a = on.back()[0];
    const FingerReadout& b = other->back()[0];
    ASSERT_GT(a.paper.force_n, 0.0f);
    EXPECT_EQ(a.paper.flags, kFlagNone);
    EXPECT_EQ(b.paper.flags, a.paper.flags);
    EXPECT_EQ(b.paper.node_id, a.paper.node_id);
    EXPECT_EQ(b.paper.force_n, a.paper.force_n);
    EXPECT_EQ(b.paper.confidence, a.paper.confidence);
  }
}

// A result is taken in at its due update, not when the background finished
// it: the SIL (all of it after each update) and a board that gets to it
// later, but in time, read the same bit for bit. A board that cannot keep
// up takes them late, counts them, and loses none.
TEST(GripperSensing, ResultsComeInAtTheirDueUpdateWhenTheBackgroundRan) {
  const SensingTables t = tables_with_levers();
  Stream s;
  s.stop_after = 1100;
  const GripperRun all = run_gripper(t, s, 1400, Background::kAll);
  const GripperRun later = run_gripper(t, s, 1400, Background::kEverySecond);
  EXPECT_EQ(all.late, 0u);
  EXPECT_EQ(later.late, 0u);
  for (size_t k = 0; k < all.readouts.size(); ++k) {
    for (size_t i = 0; i < kFingerCount; ++i) {
      const FingerReadout& x = all.readouts[k][i];
      const FingerReadout& y = later.readouts[k][i];
      ASSERT_EQ(y.model.force_n, x.model.force_n) << "tick " << k << " finger " << i;
      ASSERT_EQ(y.model.position_s_mm, x.model.position_s_mm) << "tick " << k;
      ASSERT_EQ(y.model.flags, x.model.flags) << "tick " << k;
      ASSERT_EQ(y.model.confidence, x.model.confidence) << "tick " << k;
      ASSERT_EQ(y.object.compliance_mm_per_n, x.object.compliance_mm_per_n) << "tick " << k;
    }
  }
  for (int w = 1; w < 4; ++w) EXPECT_EQ(later.jobs[w], all.jobs[w]) << to_string(FitWork(w));
  const GripperRun starved = run_gripper(t, s, 1400, Background::kOneStep);
  EXPECT_GT(starved.late, 0u);
  EXPECT_GE(starved.jobs[static_cast<int>(FitWork::kLocationFit)], kFingerCount * 2);
  for (size_t i = 0; i < kFingerCount; ++i) {
    const FingerReadout& x = all.readouts.back()[i];
    const FingerReadout& y = starved.readouts.back()[i];
    EXPECT_NE(y.model.flags & kFlagLocationPending, kFlagLocationPending) << i;
    EXPECT_NEAR(y.model.force_n, x.model.force_n, 0.02f * x.model.force_n) << i;
  }
}

// The update count wraps (after 49.7 days at 1 kHz without a reset); a
// result due across the wrap still comes in at its update.
TEST(GripperSensing, ResultsDueAcrossTheCountsWrapComeInAtTheirUpdate) {
  const SensingTables t = tables_with_levers();
  Stream s;
  s.stop_after = 1100;
  const GripperRun plain = run_gripper(t, s, 1400, Background::kAll);
  // Across the first fits (from tick 820), the later ones and the sweeps.
  for (int wrap_at = 820; wrap_at <= 1130; wrap_at += 5) {
    const GripperRun all = run_gripper(t, s, 1400, Background::kAll, wrap_at);
    const GripperRun later = run_gripper(t, s, 1400, Background::kEverySecond, wrap_at);
    EXPECT_EQ(all.late, 0u);
    EXPECT_EQ(later.late, 0u);
    for (size_t k = 0; k < plain.readouts.size(); ++k) {
      for (size_t i = 0; i < kFingerCount; ++i) {
        const FingerReadout& x = plain.readouts[k][i];
        for (const GripperRun* run : {&all, &later}) {
          const FingerReadout& y = run->readouts[k][i];
          ASSERT_EQ(y.model.force_n, x.model.force_n) << "tick " << k << " finger " << i;
          ASSERT_EQ(y.object.levels, x.object.levels) << "tick " << k << " finger " << i;
        }
      }
    }
  }
}

// The three fingers on one rope signal driven by a schedule of microstep
// steps per tick (the stream's object at 0.05 rad, kSlope[1]).
struct Scheduled {
  explicit Scheduled(const SensingTables& tables = tables_with_levers()) : t(tables) {}
  SensingTables t;
  GripperSensing g;
  DriveTracker drive;
  std::int32_t microsteps = 0;
  int k = 0;
  const FingerReadout& tick(int step) {
    microsteps += step;
    drive.update(t, microsteps);
    const float turn = drive.finger_angle_rad() - 0.05f;
    const float counts = turn > 0.0f ? kSlope[1] * turn : 0.0f;
    const auto code = static_cast<std::uint16_t>(std::round(2048.3f + counts));
    const std::uint16_t codes[kFingerCount] = {code, code, code};
    g.update(t, microsteps, codes, static_cast<std::uint32_t>(k++) * 1000u);
    return g.finger(0);
  }
};

// A result for a contact that has ended is dropped: the fit a level of the
// first contact asked for, run only once a second contact has begun (a
// board that fell far behind), must not land on the second one, which has
// not reached two levels yet.
TEST(GripperSensing, AResultForAnEndedContactIsDropped) {
  Scheduled r(synthetic_tables());
  const SensingTables& t = r.t;
  GripperSensing& g = r.g;
  int contacts = 0;
  bool was_contact = false;
  int checked = 0;
  for (int k = 0; k < 2600; ++k) {
    // Still, closing past three levels, opening until released, closing again.
    const FingerReadout& o = r.tick(k < 300 ? 0 : (k < 1000 ? 4 : (k < 1300 ? -4 : 4)));
    if (o.contact && !was_contact) {
      ++contacts;
      if (contacts == 2) {
        // The first contact's fit has waited past its update all along.
        ASSERT_GT(g.late_results(), 0u);
        g.finish_background(t);
      }
    }
    was_contact = o.contact;
    if (contacts == 2) {
      if (o.contact && o.rope_counts() < t.level_counts[1] - 0.5f) {  // below its second level
        ASSERT_NE(o.model.flags & kFlagLocationPending, 0) << "tick " << k;
        ++checked;
      }
      g.finish_background(t);
    }
  }
  EXPECT_EQ(contacts, 2);
  EXPECT_GT(checked, 10);
  // The second contact's own fits came in later.
  EXPECT_EQ(g.finger(0).model.flags & kFlagLocationPending, 0);
}

// An object sweep asked for while holding, run only after the contact has
// ended (a board that fell far behind), is dropped: no object estimate on
// a released finger, none on the next contact before its own sweep.
TEST(GripperSensing, ASweepForAnEndedContactIsDropped) {
  Scheduled r;
  for (int n = 0; n < 300; ++n) r.tick(0);
  for (int n = 0; n < 900; ++n) {  // closing past six levels, the fits done as they come
    r.tick(4);
    r.g.finish_background(r.t);
  }
  ASSERT_TRUE(r.g.finger(0).contact);
  for (int n = 0; n < 100; ++n) r.tick(0);  // holding: a sweep is asked for, and not run
  ASSERT_TRUE(r.g.background_waiting());
  ASSERT_EQ(r.g.finger(0).object.levels, 0);
  int opened = 0;
  while (r.g.finger(0).contact && opened < 2000) {
    r.tick(-4);
    ++opened;
  }
  ASSERT_FALSE(r.g.finger(0).contact);
  r.g.finish_background(r.t);
  for (int n = 0; n < 200; ++n) {
    const FingerReadout& o = r.tick(-4);
    ASSERT_EQ(o.object.levels, 0) << "released, tick " << n;
    r.g.finish_background(r.t);
  }
  EXPECT_GT(r.g.late_results(), 0u);
  bool touched = false;
  for (int n = 0; n < 1500; ++n) {
    const FingerReadout& o = r.tick(4);
    touched = touched || o.contact;
    ASSERT_EQ(o.object.levels, 0) << "closing again, tick " << n;
    r.g.finish_background(r.t);
  }
  EXPECT_TRUE(touched);
}

// A sweep for levels that have changed since it was asked for is dropped
// too: a new level asks for another.
TEST(GripperSensing, ASweepForLevelsThatHaveChangedIsDropped) {
  Scheduled r;
  for (int n = 0; n < 300; ++n) r.tick(0);
  for (int n = 0; n < 900; ++n) {
    r.tick(4);
    r.g.finish_background(r.t);
  }
  for (int n = 0; n < 100; ++n) r.tick(0);  // a sweep asked for, not run
  ASSERT_TRUE(r.g.background_waiting());
  // Closing on until a new level: the sweep's levels are old by then.
  const float signal = r.g.finger(0).rope_counts();
  float next = 0.0f;
  for (int lv = 0; lv < r.t.level_count; ++lv)
    if (r.t.level_counts[lv] > signal) {
      next = r.t.level_counts[lv];
      break;
    }
  ASSERT_GT(next, 0.0f);
  int moved = 0;
  while (r.g.finger(0).rope_counts() < next + 1.0f && moved < 3000) {
    r.tick(4);
    ++moved;
  }
  r.g.finish_background(r.t);
  for (int n = 0; n < 20; ++n) {
    const FingerReadout& o = r.tick(4);
    ASSERT_EQ(o.object.levels, 0) << "tick " << n;
    r.g.finish_background(r.t);
  }
  // Holding again: the new sweep comes in, on every level.
  for (int n = 0; n < 200; ++n) {
    r.tick(0);
    r.g.finish_background(r.t);
  }
  EXPECT_GT(r.g.finger(0).object.levels, 5);
}

// reset() forgets the jobs on their way: the next grasp reads as on a
// fresh GripperSensing, bit for bit.
TEST(GripperSensing, AResetForgetsTheJobsOnTheirWay) {
  for (int reset_at : {905, 1110, 1150}) {
    Scheduled a, b;
    for (int n = 0; n < reset_at || !a.g.background_waiting(); ++n) {
      a.tick(n < 300 ? 0 : (n < 1100 ? 4 : 0));
      a.g.background_step(a.t);  // a step an update: jobs half done
      ASSERT_LT(n, 5000);
    }
    a.g.reset(a.t);
    a.microsteps = 0;
    a.drive = DriveTracker{};
    a.k = 0;
    for (int n = 0; n < 1400; ++n) {
      const int step = n < 300 ? 0 : (n < 1100 ? 4 : 0);
      const FingerReadout& x = a.tick(step);
      const FingerReadout& y = b.tick(step);
      a.g.finish_background(a.t);
      b.g.finish_background(b.t);
      ASSERT_EQ(x.model.force_n, y.model.force_n) << "reset at " << reset_at << ", tick " << n;
      ASSERT_EQ(x.object.compliance_mm_per_n, y.object.compliance_mm_per_n) << n;
    }
    EXPECT_GT(b.g.finger(0).object.levels, 0);
  }
}

// Past the levels the fitted pair of columns reaches the fit stops (§4),
// and the read-out's quadratics for each new interval come alone, a job
// of their own; until one is in, the force is held at the last interval's
// end (the quadratic is not read past the interval it was built for). The
// three fingers on one signal ask for theirs in the same updates, and are
// served in turn: none waits behind the others every time.
TEST(GripperSensing, PastTheFittedLevelsTheReadOutsComeAlone) {
  Scheduled r;
  for (int j = 0; j < r.t.column_count; ++j) r.t.column_levels[j] = 4;
  r.g.reset(r.t);
  FingerSensing lone;
  DriveTracker lone_drive;
  int readouts = 0, held = 0;
  int finger_held[kFingerCount] = {};
  for (int n = 0; n < 2000; ++n) {
    const int step = n < 300 ? 0 : 4;
    const FingerReadout& o = r.tick(step);
    lone_drive.update(r.t, r.microsteps);
    const float counts = std::max(0.0f, kSlope[1] * (lone_drive.finger_angle_rad() - 0.05f));
    const FingerReadout& l =
        lone.update(r.t, lone_drive, static_cast<std::uint16_t>(std::round(2048.3f + counts)),
                    static_cast<std::uint32_t>(n) * 1000u);
    ASSERT_EQ(o.rope_counts(), l.rope_counts()) << n;
    // Past the table (its four levels) every interval's read-out is the
    // same straight line: only the hold while one is on its way differs.
    if (o.rope_counts() > r.t.level_counts[5] && o.model.force_n < l.model.force_n * (1.0f - 1e-4f))
      ++held;
    for (int i = 0; i < kFingerCount; ++i) {
      const FingerReadout& f = r.g.finger(i);
      if (f.rope_counts() > r.t.level_counts[5] &&
          f.model.force_n < l.model.force_n * (1.0f - 1e-4f))
        ++finger_held[i];
    }
    for (;;) {
      const BackgroundStep b = r.g.background_step(r.t);
      if (b.work == FitWork::kNone) break;
      readouts += b.work == FitWork::kReadout && b.finished ? 1 : 0;
    }
  }
  ASSERT_GT(r.g.finger(0).rope_counts(), r.t.level_counts[8]);
  EXPECT_GE(readouts, kFingerCount * 4);  // intervals 5 … 9 at least, each finger
  EXPECT_GT(held, 0);
  EXPECT_LE(held, static_cast<int>(kFitLatencyUpdates) * readouts);
  EXPECT_NEAR(r.g.finger(0).model.force_n, lone.readout().model.force_n,
              1e-5f * lone.readout().model.force_n);
  // In finger order the third would wait three times as long as the first
  // at every level (8, 16, 24 ticks here); in turn, within 2.5 times.
  const int most = *std::max_element(finger_held, finger_held + kFingerCount);
  const int least = *std::min_element(finger_held, finger_held + kFingerCount);
  EXPECT_GT(least, 0);
  EXPECT_LT(2 * most, 5 * least) << finger_held[0] << " " << finger_held[1] << " "
                                 << finger_held[2];
}

// A per-finger calibration's scales (1 + tables.finger_force_correction)
// multiply each finger's force, both methods, divide its object's give per
// newton, and change nothing else.
TEST(GripperSensing, EachFingersForceScaleMultipliesItsForcesOnly) {
  SensingTables plain = tables_with_levers();
  SensingTables scaled = plain;
  const float correction[kFingerCount] = {0.0f, 0.25f, -0.2f};
  float scale[kFingerCount];
  for (int i = 0; i < kFingerCount; ++i) {
    scaled.finger_force_correction[i] = correction[i];
    scale[i] = 1.0f + correction[i];
  }
  Stream s;
  s.stop_after = 1100;
  GripperSensing a, b;
  std::int32_t microsteps = 0;
  DriveTracker drive;
  int in_contact = 0;
  for (int k = 0; k < 1400; ++k) {
    const std::uint16_t code = noiseless_code(plain, s, k, &drive, &microsteps);
    const std::uint16_t codes[kFingerCount] = {code, code, code};
    a.update(plain, microsteps, codes, static_cast<std::uint32_t>(k) * 1000u);
    b.update(scaled, microsteps, codes, static_cast<std::uint32_t>(k) * 1000u);
    a.finish_background(plain);
    b.finish_background(scaled);
    for (int i = 0; i < kFingerCount; ++i) {
      const FingerReadout& x = a.finger(i);
      const FingerReadout& y = b.finger(i);
      ASSERT_EQ(y.contact, x.contact) << "tick " << k;
      // Both forces are scaled in integers of 2^-20 N (the model's after the fit).
      ASSERT_NEAR(y.model.force_n, x.model.force_n * scale[i],
                  2e-6f + 1e-6f * std::fabs(x.model.force_n))
          << "tick " << k << " finger " << i;
      ASSERT_NEAR(y.paper.force_n, x.paper.force_n * scale[i],
                  2e-6f + 1e-6f * std::fabs(x.paper.force_n))
          << "tick " << k << " finger " << i;
      ASSERT_EQ(y.model.position_s_mm, x.model.position_s_mm) << "tick " << k;
      ASSERT_EQ(y.model.confidence, x.model.confidence) << "tick " << k;
      ASSERT_EQ(y.paper.node_id, x.paper.node_id) << "tick " << k;
    }
    in_contact += a.finger(1).contact && a.finger(1).model.force_n > 0.0f ? 1 : 0;
  }
  EXPECT_GT(in_contact, 500);
  // The object's give per newton is per this finger's newtons.
  for (int i = 0; i < kFingerCount; ++i) {
    ASSERT_GT(a.finger(i).object.levels, 0) << i;
    EXPECT_EQ(b.finger(i).object.levels, a.finger(i).object.levels) << i;
    EXPECT_EQ(b.finger(i).object.compliance_mm_per_n,
              a.finger(i).object.compliance_mm_per_n / scale[i])
        << i;
    EXPECT_EQ(b.finger(i).object.sigma_mm_per_n, a.finger(i).object.sigma_mm_per_n / scale[i]) << i;
  }
}

}  // namespace
}  // namespace ropegrip::sensing
