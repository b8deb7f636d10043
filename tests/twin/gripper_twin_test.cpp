// The whole twin: a grasp end to end, determinism, first contact where asked,
// and bad cases refused with the reason.
#include "ropegrip/twin/gripper_twin.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace ropegrip::twin {
namespace {

// The tests check behaviour, not the mesh-converged figures: a coarse twin
// mesh keeps them quick (docs/twin.md gives the mesh study).
model::GripperConfig paper() {
  model::GripperConfig c = model::load_preset("paper");
  c.twin.mesh = model::MeshRefinement::uniform(2);
  return c;
}

TEST(GripperTwin, AGraspClosesTouchesAtTheNodeAndReachesTheForce) {
  const model::GripperConfig c = paper();
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 13;
  g.seed = 7;
  const GraspRun run = simulate_grasp(c, g);
  ASSERT_GE(run.first_contact_tick, 0);
  ASSERT_GT(run.force_reached_tick, run.first_contact_tick);
  const TwinSample& first = run.samples[static_cast<size_t>(run.first_contact_tick)];
  for (const FingerSample& f : first.fingers) {
    if (f.in_contact) {
      EXPECT_NEAR(f.true_position_s_mm, run.contact_s_mm, 1.0);
    }
  }
  const TwinSample& end = run.samples.back();
  double mean = 0.0;
  for (const FingerSample& f : end.fingers) {
    EXPECT_TRUE(f.in_contact);
    mean += f.true_force_n / 3.0;
    // The rope shortens under load on this part of the flank (docs/model.md §7).
    EXPECT_LT(f.rope_change_mm, -0.5);
  }
  EXPECT_GE(mean, c.grasp.final_force_n);
  EXPECT_LT(mean, 1.2 * c.grasp.final_force_n);
  // Stopping and holding cost little: each tick starts from the last
  // equilibrium carried on in proportion to the finger's turn, so the
  // deceleration does not throw the start out of contact, and a finger that
  // no longer moves keeps its equilibrium (docs/twin.md, "Cost").
  int stop_iterations = 0, unmoved = 0;
  for (size_t k = static_cast<size_t>(run.force_reached_tick) + 1; k < run.samples.size(); ++k) {
    for (const FingerSample& f : run.samples[k].fingers) {
      EXPECT_LE(f.newton_iterations, 3) << "tick " << k;
      stop_iterations += f.newton_iterations;
      unmoved += run.samples[k].microsteps == run.samples[k - 1].microsteps ? 1 : 0;
    }
  }
  EXPECT_GT(unmoved, 3 * 150);  // the hold (0.2 s) and more
  EXPECT_LT(stop_iterations, 300);
  std::printf(
      "[ twin ] %zu ticks, first contact %ld, force reached %ld, %d Newton iterations (%d after "
      "the force), final mean force %.3f N\n",
      run.samples.size(), run.first_contact_tick, run.force_reached_tick, run.newton_iterations,
      stop_iterations, mean);
}

TEST(GripperTwin, AGraspThatStartsOnANodeRunsOnAFinerMesh) {
  // First contact exactly on a node, the paper's case, with 4 elements per
  // contact-flank segment (the sampled contact has no step there).
  model::GripperConfig c = paper();
  c.twin.mesh.contact_flank = 4;
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 14;
  const GraspRun run = simulate_grasp(c, g);
  ASSERT_GE(run.force_reached_tick, 0);
  const TwinSample& end = run.samples.back();
  for (const FingerSample& f : end.fingers) EXPECT_GT(f.true_force_n, c.grasp.final_force_n * 0.9);
}

// Coulomb friction in a grasp (docs/twin.md, "Friction"). As the finger
// turns into the object, the contact point's motion is mostly tangential
// (52° off the normal at node 13): the flank slides toward its foot across
// the object, which is why the frictionless contact migrates toward the tip.
// Friction on the finger opposes that sliding, so with μ = 0.5 the contact
// stays nearer its first-touch node (larger s at 10 N). The contact slides at
// the cone, so of |F| = 10 N only N = |F|/√(1 + μ²) is normal; the rope
// follows the normal force (−0.17 mm/N at node 13, a force along the flank
// moves it 40× less): the rope shortens less. And with the tangential force
// added to |F| the grasp reaches the force sooner.
TEST(GripperTwin, FrictionKeepsTheContactNearItsNodeAndReducesTheRopeSignal) {
  const model::GripperConfig c = paper();
  struct AtForce {
    double time_s = -1.0, s_mm = 0.0, rope_mm = 0.0, first_s_mm = 0.0;
  };
  auto run_with = [&](double mu) {
    GraspCase g;
    g.diameter_mm = 90.0;
    g.contact_node = 13;
    g.friction_coefficient = mu;
    const GraspRun run = simulate_grasp(c, g);
    EXPECT_GE(run.force_reached_tick, 0);
    AtForce at;
    for (const TwinSample& t : run.samples) {
      if (t.fingers[0].true_force_n >= c.grasp.final_force_n) {
        at = {t.time_s, t.fingers[0].true_position_s_mm, t.fingers[0].rope_change_mm,
              run.contact_s_mm};
        break;
      }
    }
    EXPECT_GE(at.time_s, 0.0);
    for (const FingerSample& f : run.samples.back().fingers) {
      EXPECT_TRUE(f.in_contact);
      EXPECT_GT(f.true_force_n, c.grasp.final_force_n);
    }
    return at;
  };
  const AtForce dry = run_with(0.0);
  const AtForce rough = run_with(0.5);
  std::printf(
      "[ friction ] at 10 N, finger 1: mu 0: t %.3f s, s %.2f mm, rope %.4f mm; "
      "mu 0.5: t %.3f s, s %.2f mm, rope %.4f mm\n",
      dry.time_s, dry.s_mm, dry.rope_mm, rough.time_s, rough.s_mm, rough.rope_mm);
  EXPECT_GT(rough.s_mm, dry.s_mm + 2.0);          // nearer node 13 (s = 55.6 mm)
  EXPECT_LT(rough.s_mm, rough.first_s_mm - 5.0);  // but it still rolls toward the tip
  EXPECT_GT(rough.rope_mm, dry.rope_mm);          // both negative: it shortens less
  EXPECT_LT(rough.rope_mm / dry.rope_mm, 1.0 / std::sqrt(1.0 + 0.25));
  EXPECT_LT(rough.time_s, dry.time_s);
}

TEST(GripperTwin, IsDeterministicForASeed) {
  const model::GripperConfig c = paper();
  GraspCase g;
  g.diameter_mm = 100.0;
  g.contact_node = 11;
  g.seed = 3;
  const GraspRun a = simulate_grasp(c, g);
  const GraspRun b = simulate_grasp(c, g);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (size_t k = 0; k < a.samples.size(); ++k) {
    for (int i = 0; i < kFingerCount; ++i) {
      const FingerSample& x = a.samples[k].fingers[static_cast<size_t>(i)];
      const FingerSample& y = b.samples[k].fingers[static_cast<size_t>(i)];
      ASSERT_EQ(x.adc_code, y.adc_code);
      ASSERT_EQ(x.true_force_n, y.true_force_n);
      ASSERT_EQ(x.reference_force_n, y.reference_force_n);
    }
  }
  g.seed = 4;
  const GraspRun other = simulate_grasp(c, g);
  EXPECT_NE(other.truths[0].modulus_mpa, a.truths[0].modulus_mpa);
}

// The fingers settled on two or three threads: the same grasp, bit for bit,
// rigid with friction (the stick state) and compliant (the give's own loop).
TEST(GripperTwin, SolverThreadsGiveTheSameGraspBitForBit) {
  const model::GripperConfig c = paper();
  GraspCase rigid;
  rigid.diameter_mm = 90.0;
  rigid.contact_node = 13;
  rigid.friction_coefficient = 0.5;
  GraspCase soft = rigid;
  soft.friction_coefficient = 0.0;
  soft.object_stiffness_n_per_mm = 5.0;
  GraspCase soft_friction = soft;  // the give settled along a held direction
  soft_friction.friction_coefficient = 0.5;
  for (const GraspCase& g : {rigid, soft, soft_friction}) {
    const GraspRun one = simulate_grasp(c, g, 1);
    for (int threads : {2, 3}) {
      const GraspRun many = simulate_grasp(c, g, threads);
      ASSERT_EQ(one.samples.size(), many.samples.size()) << threads << " threads";
      EXPECT_EQ(one.newton_iterations, many.newton_iterations);
      EXPECT_EQ(one.force_reached_tick, many.force_reached_tick);
      for (size_t k = 0; k < one.samples.size(); ++k) {
        for (int i = 0; i < kFingerCount; ++i) {
          const FingerSample& x = one.samples[k].fingers[static_cast<size_t>(i)];
          const FingerSample& y = many.samples[k].fingers[static_cast<size_t>(i)];
          ASSERT_EQ(x.adc_code, y.adc_code) << "tick " << k << " finger " << i + 1;
          ASSERT_EQ(x.true_force_n, y.true_force_n) << "tick " << k << " finger " << i + 1;
          ASSERT_EQ(x.true_position_s_mm, y.true_position_s_mm);
          ASSERT_EQ(x.rope_change_mm, y.rope_change_mm);
          ASSERT_EQ(x.reference_force_n, y.reference_force_n);
          ASSERT_EQ(x.object_give_mm, y.object_give_mm);
          ASSERT_EQ(x.newton_iterations, y.newton_iterations);
        }
      }
    }
  }
  // The solves really were shared out: the run had ticks in contact.
  EXPECT_GT(simulate_grasp(c, rigid, 2).newton_iterations, 100);
}

// A tick that throws leaves the fingers part-settled, and which ones depends
// on the threads: the twin refuses to go on from there, on any thread count,
// and the failure itself is the same.
TEST(GripperTwin, AfterAFailedTickTheTwinRefusesToStep) {
  // A penalty of 10⁹ N/mm (the config's largest): Newton cannot follow the
  // first touch, the tick throws.
  model::GripperConfig c = paper();
  c.twin.rigid_contact_stiffness_n_per_mm = 1e9;
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 11;
  std::string first_failure;
  for (int threads : {1, 2}) {
    GripperTwin twin(c, g, threads);
    TrapezoidMove move(model::microsteps_per_mm(c.drive), c.grasp.closing_speed_mm_per_s,
                       c.grasp.acceleration_mm_per_s2);
    const long target =
        static_cast<long>(c.linkage.max_travel_mm * model::microsteps_per_mm(c.drive));
    const double dt = 1.0 / c.grasp.control_rate_hz;
    std::string failure;
    double t = 0.0;
    for (int tick = 0; tick < 20000 && failure.empty(); ++tick, t += dt) {
      try {
        twin.step(t, move.advance(dt, target));
      } catch (const GraspFailure& e) {
        failure = e.what();
      }
    }
    ASSERT_FALSE(failure.empty()) << threads << " threads: the case no longer fails";
    if (first_failure.empty()) first_failure = failure;
    EXPECT_EQ(failure, first_failure) << threads << " threads";
    try {
      twin.step(t, move.advance(dt, target));
      ADD_FAILURE() << threads << " threads: a step after the failure ran";
    } catch (const std::logic_error& e) {
      EXPECT_NE(std::string(e.what()).find("step() after a tick that threw"), std::string::npos);
    }
  }
}

// A gripper seed fixes the fingers' hidden departures across cases; the
// noise still follows the case's seed. Without one, nothing moved: the
// departures are drawn from the case's seed as before.
TEST(GripperTwin, AGripperSeedKeepsTheSameFingersAcrossCases) {
  const model::GripperConfig c = paper();
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 13;
  g.seed = 3;
  const GraspCase plain = g;  // no gripper seed
  const GripperTwin own(c, g);
  g.gripper_seed = 77;
  const GripperTwin first(c, g);
  g.seed = 4;
  g.diameter_mm = 100.0;
  const GripperTwin second(c, g);
  g.gripper_seed = 78;
  const GripperTwin other_gripper(c, g);
  for (int i = 0; i < kFingerCount; ++i) {
    EXPECT_EQ(first.truth(i).modulus_mpa, second.truth(i).modulus_mpa) << i;
    EXPECT_EQ(first.truth(i).pivot_radius_mm, second.truth(i).pivot_radius_mm) << i;
    EXPECT_EQ(first.truth(i).sensor_offset_counts, second.truth(i).sensor_offset_counts) << i;
    EXPECT_NE(first.truth(i).modulus_mpa, other_gripper.truth(i).modulus_mpa) << i;
    EXPECT_NE(first.truth(i).modulus_mpa, own.truth(i).modulus_mpa) << i;
  }
  // The config's own per-finger moduli are the fingers' nominal ones.
  model::GripperConfig factored = c;
  factored.material.finger_modulus_factors = {1.1, 1.0, 0.95};
  factored.twin.modulus_spread = 0.0;
  const GripperTwin nominal(factored, g);
  EXPECT_DOUBLE_EQ(nominal.truth(0).modulus_mpa, 1.1 * c.material.youngs_modulus_mpa);
  EXPECT_DOUBLE_EQ(nominal.truth(2).modulus_mpa, 0.95 * c.material.youngs_modulus_mpa);
  // Without a gripper seed the departures follow the case's seed, drawn as
  // before gripper seeds existed (seed 3's moduli then, to 1e-9 for libm).
  const GripperTwin again(c, plain);
  EXPECT_NEAR(again.truth(0).modulus_mpa, 34.551263901331637, 1e-9);
  EXPECT_NEAR(again.truth(1).modulus_mpa, 35.306117744916733, 1e-9);
  EXPECT_NEAR(again.truth(2).modulus_mpa, 34.859327510596366, 1e-9);
  // The noise follows the case's seed: the same gripper under seeds 3 and 4
  // reads other codes at rest.
  GraspCase a = plain, b = plain;
  a.gripper_seed = b.gripper_seed = 77;
  b.seed = 4;
  GripperTwin ta(c, a), tb(c, b);
  int differ = 0;
  for (int k = 0; k < 50; ++k) {
    const std::uint32_t ca = ta.step(0.001 * k, 0).fingers[0].adc_code;
    const std::uint32_t cb = tb.step(0.001 * k, 0).fingers[0].adc_code;
    differ += ca != cb ? 1 : 0;
  }
  EXPECT_GT(differ, 5);
}

TEST(GripperTwin, ACompliantObjectGivesWayFOverKInSeriesWithTheFinger) {
  const model::GripperConfig c = paper();
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 13;
  g.seed = 3;
  const GraspRun rigid = simulate_grasp(c, g);
  g.object_stiffness_n_per_mm = 2.0;
  const GraspRun soft = simulate_grasp(c, g);
  long in_contact = 0;
  for (const TwinSample& s : soft.samples) {
    for (const FingerSample& f : s.fingers) {
      if (!f.in_contact) continue;
      ++in_contact;
      // The spring and the contact agree to the solver's tolerance.
      ASSERT_NEAR(f.object_give_mm, f.true_force_n / 2.0, 1e-5 * std::max(1.0, f.true_force_n));
    }
  }
  EXPECT_GT(in_contact, 1000);
  for (const TwinSample& s : rigid.samples)
    for (const FingerSample& f : s.fingers) ASSERT_EQ(f.object_give_mm, 0.0);
  // At the same drive position the soft object is pressed less: with a
  // finger about 1 N/mm stiff at its contact, a 2 N/mm spring in series
  // keeps about two thirds of the rigid force.
  const TwinSample* a = nullptr;
  const TwinSample* b = nullptr;
  for (const TwinSample& s : rigid.samples)
    if (s.fingers[0].true_force_n > 7.0 && a == nullptr) a = &s;
  ASSERT_NE(a, nullptr);
  for (const TwinSample& s : soft.samples)
    if (s.microsteps == a->microsteps && b == nullptr) b = &s;
  ASSERT_NE(b, nullptr);
  const double ratio = b->fingers[0].true_force_n / a->fingers[0].true_force_n;
  EXPECT_GT(ratio, 0.5);
  EXPECT_LT(ratio, 0.8);
  // The soft grasp needs more travel to reach the final force.
  EXPECT_GT(soft.samples[static_cast<size_t>(soft.force_reached_tick)].microsteps,
            rigid.samples[static_cast<size_t>(rigid.force_reached_tick)].microsteps);
}

// With friction the force's direction alternates from one give to the next;
// held for the tick, the give settles along it (docs/twin.md "Compliant
// object"). Before, this grasp stopped at 1.590 s: "the compliant object's
// give did not settle".
TEST(GripperTwin, ACompliantObjectWithFrictionSettlesItsGive) {
  const model::GripperConfig c = paper();
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 11;
  g.friction_coefficient = 0.5;
  g.object_stiffness_n_per_mm = 5.0;
  const GraspRun run = simulate_grasp(c, g);
  ASSERT_GE(run.force_reached_tick, 0);
  long in_contact = 0;
  for (const TwinSample& s : run.samples) {
    for (const FingerSample& f : s.fingers) {
      if (!f.in_contact) continue;
      ++in_contact;
      // The spring takes the whole force, friction included, to the
      // settle's own test |δ − F/k|·k ≤ 10⁻⁵·max(1, F).
      ASSERT_NEAR(f.object_give_mm, f.true_force_n / 5.0,
                  1e-5 * std::max(1.0, f.true_force_n) / 5.0);
    }
  }
  EXPECT_GT(in_contact, 1000);
  // Friction on a soft object: the force still reaches the final 10 N.
  double mean = 0.0;
  for (const FingerSample& f : run.samples.back().fingers) mean += f.true_force_n / 3.0;
  EXPECT_GT(mean, c.grasp.final_force_n);
}

TEST(GripperTwin, RefusesCasesItCannotRun) {
  const model::GripperConfig c = paper();
  GraspCase g;
  g.contact_node = 9;
  try {
    GripperTwin twin(c, g);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("contact node 9 is not on the contact flank"),
              std::string::npos);
  }
  g.contact_node = 14;
  g.diameter_mm = 200.0;
  EXPECT_THROW(GripperTwin(c, g), std::invalid_argument);
  g.diameter_mm = 90.0;
  for (int threads : {0, 4}) {
    try {
      GripperTwin twin(c, g, threads);
      FAIL() << threads;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("solver threads " + std::to_string(threads) +
                                           ": expected 1 to 3"),
                std::string::npos)
          << e.what();
    }
  }
}

// A grasp keeps every tick: one that would take more than kMaxGraspTicks
// (a crawling closing speed, an hour's hold) is refused before it runs and
// names its keys, where it used to run out of memory or overflow the count.
TEST(GripperTwin, RefusesAGraspTooLongToKeep) {
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 13;
  for (int which = 0; which < 3; ++which) {
    model::GripperConfig c = paper();
    if (which == 0) c.grasp.closing_speed_mm_per_s = 1e-3;
    if (which == 1) c.grasp.closing_speed_mm_per_s = 1e-300;
    if (which == 2) c.grasp.hold_s = 3600.0;
    try {
      simulate_grasp(c, g);
      ADD_FAILURE() << "case " << which;
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("grasp.closing_speed_mm_per_s"), std::string::npos) << what;
      EXPECT_NE(what.find("expected at most 2500000"), std::string::npos) << what;
      EXPECT_LT(what.size(), 400u) << what;
    }
  }
}

}  // namespace
}  // namespace ropegrip::twin
