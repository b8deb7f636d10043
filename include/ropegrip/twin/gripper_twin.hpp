// The digital twin of the whole gripper (DESIGN.md §2.3): three nonlinear
// fingers at 120° around the axis, each with its own hidden departures from
// the design, one sleeve driving all of them through the backlash and the
// linkages, a spherical object on the axis, and the sensors. It is the plant
// behind `ropegrip simulate`, the experiment and the SIL firmware: it takes a
// microstep position per control tick and returns what the MCU would read,
// plus the hidden truth for logs and scoring.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "ropegrip/model/drive_train.hpp"
#include "ropegrip/model/finger_model.hpp"
#include "ropegrip/twin/contact.hpp"
#include "ropegrip/twin/corotational_frame.hpp"
#include "ropegrip/twin/newton_solver.hpp"
#include "ropegrip/twin/rope_tension.hpp"
#include "ropegrip/twin/sensors.hpp"

namespace ropegrip::twin {

inline constexpr int kFingerCount = model::kFingerCount;

struct GraspCase {
  double diameter_mm = 90.0;
  int contact_node = 13;  // first contact falls on this interface node
  // >= 0: first contact at this arc length from the tip instead of at the node
  // (the sensing-table generator sweeps s continuously).
  double contact_s_mm = -1.0;
  std::uint64_t seed = 1;
  // Set: the fingers' hidden departures (modulus, pivot radius, sensor
  // offset) are drawn from this seed, so every case that names it grasps
  // with the same gripper; the sensor and reference noise still come from
  // `seed`. Unset: all from `seed` (each case its own gripper).
  std::optional<std::uint64_t> gripper_seed;
  double modulus_error = 0.0;  // twin E = config E · (1 + modulus_error)
  // The rope's effective radius on the pulley (the rope's own thickness, how
  // it seats in the groove) against the config's: twin radius = config
  // radius · (1 + pulley_radius_error). The sensor turns less per mm of rope.
  double pulley_radius_error = 0.0;
  // > 0: the object's surface under each finger sits on a spring of this
  // stiffness in series with the finger (gives way F/k); 0: rigid.
  double object_stiffness_n_per_mm = 0.0;
  double friction_coefficient = -1.0;  // < 0: the config's twin.friction_coefficient
};

// What one finger's sensors and the hidden truth say after a tick.
struct FingerSample {
  std::uint32_t adc_code = 0;       // angle sensor (what the MCU reads)
  double rope_change_mm = 0.0;      // truth: rope path length change since rest
  double angle_rad = 0.0;           // truth: finger angle about its pivot
  double true_force_n = 0.0;        // truth: |contact force|
  double true_position_s_mm = 0.0;  // truth: force-weighted contact arc length (0 if none)
  double reference_force_n = 0.0;   // the object's force sensor (measured, noisy)
  bool in_contact = false;
  double object_give_mm = 0.0;  // truth: compliant object's give under this finger (F/k)
  // Truth: distance from the pivot to the line of the contact force (through
  // the object's centre): the object's approach per radian of finger turn.
  double force_lever_mm = 0.0;
  int newton_iterations = 0;
};

struct TwinSample {
  double time_s = 0.0;
  long microsteps = 0;
  double sleeve_travel_mm = 0.0;  // commanded (before backlash)
  std::array<FingerSample, kFingerCount> fingers;
};

// One finger's hidden departures from the design (drawn from the seed).
struct FingerTruth {
  double modulus_mpa = 0.0;
  double pivot_radius_mm = 0.0;
  double sensor_offset_counts = 0.0;
  double pulley_radius_mm = 0.0;
};

class GripperTwin {
 public:
  // Throws std::invalid_argument when the case cannot be run (node not on the
  // contact flank, object the gripper cannot open around or reach, …).
  // solver_threads: the fingers are independent within a tick, so up to three
  // threads settle them side by side (the same result, bit for bit, as one);
  // 1 runs everything on the caller's thread.
  GripperTwin(const model::GripperConfig& config, const GraspCase& grasp, int solver_threads = 1);
  ~GripperTwin();
  GripperTwin(const GripperTwin&) = delete;
  GripperTwin& operator=(const GripperTwin&) = delete;

  // Moves the stepper to `microsteps` (absolute, 0 = open) at time t and
  // settles every finger there (quasi-static). Throws std::runtime_error if an
  // equilibrium cannot be found (never returns an unconverged state); after
  // that the twin is done, and a further step() throws std::logic_error.
  const TwinSample& step(double time_s, long microsteps);
  const TwinSample& last() const { return sample_; }

  const FingerTruth& truth(int finger) const;
  const model::ObjectPlacement& placement() const { return placement_; }
  const model::FingerModel& design() const { return design_; }
  double contact_s_mm() const { return contact_s_mm_; }

 private:
  struct Finger;
  class FingerWorkers;
  // Settles finger i at this tick's sleeve travel (the body of step()).
  void step_finger(int i, double time_s, double travel);
  // Compliant object: settles the give of the surface under finger f (its
  // circle at `centre` now) and returns where the circle ends.
  Eigen::Vector2d settle_give(Finger& f, const Eigen::Vector2d& centre, double radius,
                              double angle_rad, int finger, double time_s, int* iterations);
  model::FingerModel design_;
  GraspCase grasp_;
  double contact_s_mm_ = 0.0;
  model::ObjectPlacement placement_;
  std::vector<std::unique_ptr<Finger>> fingers_;
  model::Backlash backlash_;
  TwinSample sample_;
  NewtonOptions solver_options_;
  std::unique_ptr<FingerWorkers> workers_;  // null with one solver thread
  bool solved_last_tick_ = false;           // any finger ran Newton in the last step()
  bool failed_ = false;                     // a step() threw: the twin is done
};

// A trapezoidal move (the firmware's closing profile): microstep position at
// time t for a move toward `target` at the configured speed and acceleration.
class TrapezoidMove {
 public:
  TrapezoidMove(double steps_per_mm, double speed_mm_per_s, double acceleration_mm_per_s2);
  // Advances by dt toward target (microsteps); decelerates to stop on it.
  long advance(double dt_s, long target);
  long position() const { return static_cast<long>(std::floor(position_)); }
  double speed_steps_per_s() const { return speed_; }
  // Begin decelerating now and stop as soon as possible.
  void stop_soon();

 private:
  double max_speed_;  // steps/s
  double acceleration_;
  double position_ = 0.0;
  double speed_ = 0.0;
  bool stopping_ = false;
};

// One whole grasp on the twin: open → close at the profile → contact → stop
// when the mean true force reaches the final force → hold. Every control
// tick is one sample.
// The twin could not follow the grasp its config and case ask for: no
// equilibrium (a force or a deflection beyond what the model carries), the
// object not gripped within the travel, no rest state. A consequence of the
// input, named with its numbers; not a defect of the program.
struct GraspFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct GraspRun {
  std::vector<TwinSample> samples;
  long first_contact_tick = -1;  // first tick with any finger in contact
  long force_reached_tick = -1;  // first tick at the final force
  std::array<FingerTruth, kFingerCount> truths;
  model::ObjectPlacement placement;
  double contact_s_mm = 0.0;
  int newton_iterations = 0;
};

// A grasp keeps every control tick: at most this many (2.5 · 10⁶, 42 min at
// 1 kHz, about 0.6 GB of samples); a longer one is refused before it runs.
inline constexpr long kMaxGraspTicks = 2500000;
GraspRun simulate_grasp(const model::GripperConfig& config, const GraspCase& grasp,
                        int solver_threads = 1);

}  // namespace ropegrip::twin
