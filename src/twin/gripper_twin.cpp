#include "ropegrip/twin/gripper_twin.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <limits>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <thread>

#include "ropegrip/model/angles.hpp"

namespace ropegrip::twin {

using model::angle_for_travel_rad;
using model::Backlash;
using model::finger_linkage;
using model::FingerLinkage;
using model::microsteps_per_mm;
using model::place_object;
using model::plane_to_finger;
using model::sleeve_travel_mm;

namespace {

model::FingerMesh twin_mesh(const model::FingerGeometry& g, const model::GripperConfig& c) {
  return model::build_finger_mesh(g, c.twin.mesh);
}

std::string fmt(double v, int precision = 3) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(precision);
  out << v;
  return out.str();
}

}  // namespace

struct GripperTwin::Finger {
  Finger(const model::FingerModel& design, const FingerTruth& t, std::uint64_t sensor_seed,
         std::uint64_t reference_seed)
      : truth(t),
        linkage(finger_linkage(design.config.linkage, t.pivot_radius_mm)),
        mesh(twin_mesh(design.geometry, design.config)),
        rope(model::build_rope_model(design.geometry, mesh, design.config.rope)),
        frame(build_nonlinear_frame_model(mesh, t.modulus_mpa, RopeTension::couplings(rope))),
        data(frame),
        rope_term(rope, mesh),
        contact(design.geometry, mesh, 0.5 * design.config.finger.flank_thickness_mm,
                design.config.twin.rigid_contact_stiffness_n_per_mm),
        angle(design.config.sensor, t.pulley_radius_mm, t.sensor_offset_counts, sensor_seed),
        reference(design.config.twin.reference_noise_n, reference_seed),
        zero_load(Eigen::VectorXd::Zero(frame.dof_count)),
        q_last(Eigen::VectorXd::Zero(frame.dof_count)),
        q_scratch(Eigen::VectorXd::Zero(frame.dof_count)),
        q_give(Eigen::VectorXd::Zero(frame.dof_count)) {}

  FingerTruth truth;
  FingerLinkage linkage;
  model::FingerMesh mesh;
  model::RopeModel rope;
  NonlinearFrameModel frame;
  NonlinearFrameData data;
  RopeTension rope_term;
  CircleContact contact;
  AngleSensor angle;
  ReferenceForceSensor reference;
  Eigen::VectorXd zero_load;
  double rest_rope_mm = 0.0;
  // The last two equilibria in contact, for a linear predictor of the next,
  // and the finger's turn between them.
  Eigen::VectorXd q_last;
  Eigen::VectorXd q_scratch;
  Eigen::VectorXd q_give;  // settle_give: the state before a give step, for its retry
  double last_step_rad = 0.0;
  // The linkage's last answer: the finger angle at last_travel_mm.
  bool has_travel = false;
  double last_travel_mm = 0.0;
  double last_angle_rad = 0.0;
  bool last_in_contact = false;
  bool stick_changed = false;  // the last commit() changed the friction state
  Eigen::Vector2d previous_centre = Eigen::Vector2d::Zero();
  double previous_angle = 0.0;
  bool has_previous = false;
  bool at_rest = true;
  // At rest the finger does not move, so its clearance shrinks by at most
  // the object's travel: a lower bound, made exact when it reaches zero.
  double clearance_bound_mm = -1.0;
  // A compliant object: the surface under this finger has given way by
  // give_mm along give_dir (finger frame, into the object), F = k · give.
  double give_mm = 0.0;
  Eigen::Vector2d give_dir = Eigen::Vector2d::Zero();
  double give_slope_n_per_mm = 1.0;  // −dF/d(give) at the last solve, for the next
  double last_give_step_mm = 0.0;    // the give's change over the last tick
  double give_previous_mm = 0.0;     // the give at the end of the last tick
};

// Worker threads that settle some of the fingers of a tick while the caller
// settles the others: finger i runs on thread i mod n, thread 0 the
// caller's. Each finger touches only its own state and its own FingerSample,
// so the result does not depend on the order. A finger's solve in contact
// costs some 20 µs, about what a sleep and a wake-up cost, so a worker waits
// for the next tick spinning for a while before it sleeps; the caller, who
// has the larger share, hardly spins. The spins are bounded in time, not in
// pauses (a pause is 10–140 cycles by CPU), and short: on a machine with
// fewer free cores than threads a spinning thread takes the core the other
// one needs.
class GripperTwin::FingerWorkers {
 public:
  FingerWorkers(GripperTwin& twin, int threads) : twin_(twin), threads_(threads) {
    for (int w = 1; w < threads; ++w) slots_.push_back(std::make_unique<Slot>());
    int started = 0;
    try {
      for (int w = 1; w < threads; ++w, ++started)
        slots_[static_cast<size_t>(w - 1)]->thread = std::thread([this, w] { serve(w); });
    } catch (const std::system_error& e) {
      stop(started);
      throw std::runtime_error("twin: could not start solver thread " +
                               std::to_string(started + 2) + " of " + std::to_string(threads) +
                               " (" + e.what() + "); expected fewer solver threads");
    }
  }

  ~FingerWorkers() { stop(static_cast<int>(slots_.size())); }

  FingerWorkers(const FingerWorkers&) = delete;
  FingerWorkers& operator=(const FingerWorkers&) = delete;

  // Settles every finger at this tick; rethrows the failure of the lowest
  // finger that failed.
  void run(double time_s, double travel) {
    time_s_ = time_s;
    travel_ = travel;
    errors_ = {};
    for (auto& s : slots_) {
      {
        std::lock_guard<std::mutex> lock(s->mutex);
        s->requested.fetch_add(1, std::memory_order_release);
      }
      s->wake.notify_one();
    }
    settle(0);
    for (auto& s : slots_) {
      const std::uint64_t target = s->requested.load(std::memory_order_relaxed);
      auto done = [&] { return s->done.load(std::memory_order_acquire) == target; };
      if (!spin_until(done, kCallerSpin)) {
        std::unique_lock<std::mutex> lock(s->mutex);
        s->finished.wait(lock, done);
      }
    }
    for (const std::exception_ptr& e : errors_) {
      if (e) std::rethrow_exception(e);
    }
  }

 private:
  struct Slot {
    std::thread thread;
    std::mutex mutex;
    std::condition_variable wake, finished;
    std::atomic<std::uint64_t> requested{0}, done{0};
    bool quit = false;  // under mutex
  };

  static constexpr std::chrono::microseconds kWorkerSpin{50};
  static constexpr std::chrono::microseconds kCallerSpin{5};

  static void relax() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#else
    std::this_thread::yield();
#endif
  }

  template <typename Ready>
  static bool spin_until(Ready ready, std::chrono::microseconds budget) {
    const auto end = std::chrono::steady_clock::now() + budget;
    for (;;) {
      for (int k = 0; k < 32; ++k) {
        if (ready()) return true;
        relax();
      }
      if (std::chrono::steady_clock::now() >= end) return ready();
    }
  }

  // Stops and joins the first `count` workers.
  void stop(int count) {
    for (int w = 0; w < count; ++w) {
      Slot& s = *slots_[static_cast<size_t>(w)];
      {
        std::lock_guard<std::mutex> lock(s.mutex);
        s.quit = true;
        s.requested.fetch_add(1, std::memory_order_release);
      }
      s.wake.notify_one();
    }
    for (int w = 0; w < count; ++w) slots_[static_cast<size_t>(w)]->thread.join();
  }

  void settle(int thread) {
    for (int i = thread; i < kFingerCount; i += threads_) {
      try {
        twin_.step_finger(i, time_s_, travel_);
      } catch (...) {
        errors_[static_cast<size_t>(i)] = std::current_exception();
        return;
      }
    }
  }

  void serve(int w) {
    Slot& s = *slots_[static_cast<size_t>(w - 1)];
    std::uint64_t seen = 0;
    for (;;) {
      auto asked = [&] { return s.requested.load(std::memory_order_acquire) != seen; };
      if (!spin_until(asked, kWorkerSpin)) {
        std::unique_lock<std::mutex> lock(s.mutex);
        s.wake.wait(lock, asked);
      }
      seen = s.requested.load(std::memory_order_acquire);
      {
        std::lock_guard<std::mutex> lock(s.mutex);
        if (s.quit) return;
      }
      settle(w);
      {
        std::lock_guard<std::mutex> lock(s.mutex);
        s.done.store(seen, std::memory_order_release);
      }
      s.finished.notify_one();
    }
  }

  GripperTwin& twin_;
  const int threads_;
  std::vector<std::unique_ptr<Slot>> slots_;
  double time_s_ = 0.0;  // this tick's, written before `requested` is raised
  double travel_ = 0.0;
  std::array<std::exception_ptr, kFingerCount> errors_;
};

GripperTwin::GripperTwin(const model::GripperConfig& config, const GraspCase& grasp,
                         int solver_threads)
    : design_(model::build_finger_model(config)),
      grasp_(grasp),
      backlash_(config.drive.backlash_mm, 0.0) {
  const model::FingerGeometry& g = design_.geometry;
  if (grasp.contact_s_mm >= 0.0) {
    const double s_end = g.contact_s_mm(g.contact_foot_node);
    if (!(grasp.contact_s_mm < s_end) || !std::isfinite(grasp.contact_s_mm)) {
      throw std::invalid_argument("contact position " + fmt(grasp.contact_s_mm) +
                                  " mm: expected an arc length from 0 (tip) to below " +
                                  fmt(s_end) + " mm (the contact flank's foot)");
    }
  } else if (!g.is_contact_node(grasp.contact_node)) {
    throw std::invalid_argument("contact node " + std::to_string(grasp.contact_node) +
                                " is not on the contact flank: expected a node from " +
                                std::to_string(g.tip_node + 1) + " to " +
                                std::to_string(g.contact_foot_node - 1));
  }
  if (!(grasp.diameter_mm > 0.0) || !std::isfinite(grasp.diameter_mm)) {
    throw std::invalid_argument("object diameter " + fmt(grasp.diameter_mm) +
                                " mm: expected a positive, finite diameter");
  }
  if (!(grasp.modulus_error > -0.9 && grasp.modulus_error < 10.0)) {
    throw std::invalid_argument("modulus error " + fmt(grasp.modulus_error) +
                                ": expected a fraction in (-0.9, 10)");
  }
  if (!(grasp.pulley_radius_error > -0.5 && grasp.pulley_radius_error < 0.5)) {
    throw std::invalid_argument("pulley radius error " + fmt(grasp.pulley_radius_error) +
                                ": expected a fraction in (-0.5, 0.5)");
  }
  if (solver_threads < 1 || solver_threads > kFingerCount) {
    throw std::invalid_argument("solver threads " + std::to_string(solver_threads) +
                                ": expected 1 to " + std::to_string(kFingerCount) +
                                " (one a finger at most)");
  }
  if (!(grasp.object_stiffness_n_per_mm >= 0.0) ||
      !std::isfinite(grasp.object_stiffness_n_per_mm)) {
    throw std::invalid_argument("object stiffness " + fmt(grasp.object_stiffness_n_per_mm) +
                                " N/mm: expected 0 (rigid) or a positive stiffness");
  }
  contact_s_mm_ =
      grasp.contact_s_mm >= 0.0 ? grasp.contact_s_mm : g.contact_s_mm(grasp.contact_node);
  // Far tighter than anything measured: 1e-7 N against forces of newtons, and
  // 1e-5 mm against a rope resolution of ~0.01 mm per ADC count.
  solver_options_.force_tolerance_n = 1e-5;
  solver_options_.displacement_tolerance_mm = 1e-4;
  // The grasp never asks for the tangent's inertia at each tick's solution.
  solver_options_.check_stability = false;
  placement_ =
      place_object(g, config.finger, finger_linkage(config.linkage, config.linkage.pivot_radius_mm),
                   grasp.diameter_mm, contact_s_mm_);
  NoiseSource draw(grasp.seed);
  NoiseSource gripper_draw(grasp.gripper_seed.value_or(0));
  // Without a gripper seed the departures interleave with the noise seeds in
  // one stream, as they always have (the same seed gives the same grasp).
  NoiseSource& hidden = grasp.gripper_seed ? gripper_draw : draw;
  const model::TwinParams& tw = config.twin;
  for (int i = 0; i < kFingerCount; ++i) {
    FingerTruth t;
    t.modulus_mpa = config.material.youngs_modulus_mpa *
                    config.material.finger_modulus_factors[static_cast<std::size_t>(i)] *
                    (1.0 + grasp.modulus_error) * (1.0 + tw.modulus_spread * hidden.gaussian());
    t.pivot_radius_mm = config.linkage.pivot_radius_mm + tw.pivot_spread_mm * hidden.gaussian();
    t.sensor_offset_counts =
        tw.sensor_offset_counts + tw.sensor_offset_spread_counts * hidden.gaussian();
    // Not drawn: the seed's other draws stay as they were.
    t.pulley_radius_mm = config.rope.pulley_radius_mm * (1.0 + grasp.pulley_radius_error);
    const std::uint64_t sensor_seed = draw.next_u64();
    const std::uint64_t reference_seed = draw.next_u64();
    fingers_.push_back(std::make_unique<Finger>(design_, t, sensor_seed, reference_seed));
    Finger& f = *fingers_.back();
    f.contact.set_friction(grasp.friction_coefficient >= 0.0 ? grasp.friction_coefficient
                                                             : config.twin.friction_coefficient);
    // Rest: the rope tension alone deforms the finger a little; the sensor
    // zero is this state (free motion moves nothing).
    reset(f.data);
    const NewtonReport rest =
        solve_static(f.frame, f.data, f.zero_load, 1, NewtonOptions{}, {&f.rope_term});
    if (!rest.converged) throw GraspFailure("twin: rope-tension rest state: " + rest.reason);
    f.rest_rope_mm = model::rope_length_mm(f.rope, f.mesh, f.data.q);
  }
  if (solver_threads > 1) workers_ = std::make_unique<FingerWorkers>(*this, solver_threads);
}

GripperTwin::~GripperTwin() = default;  // the workers stop before the fingers go

const FingerTruth& GripperTwin::truth(int finger) const {
  return fingers_.at(static_cast<size_t>(finger))->truth;
}

const TwinSample& GripperTwin::step(double time_s, long microsteps) {
  if (failed_) {
    throw std::logic_error(
        "twin: step() after a tick that threw: the fingers are part-settled; start a new "
        "GripperTwin");
  }
  const model::GripperConfig& c = design_.config;
  sample_.time_s = time_s;
  sample_.microsteps = microsteps;
  sample_.sleeve_travel_mm = sleeve_travel_mm(c.drive, microsteps);
  // The links see the sleeve through the play; the finger rests on its open
  // stop below zero travel.
  const double travel =
      std::clamp(backlash_.update(sample_.sleeve_travel_mm), 0.0, c.linkage.max_travel_mm);
  // A failed tick leaves its fingers part-settled (which ones, depends on the
  // threads): nothing may go on from there.
  failed_ = true;
  // Off the object no finger solves, and a finger is settled faster than it
  // is handed to another thread: the workers take part only while solving.
  if (workers_ && solved_last_tick_) {
    workers_->run(time_s, travel);
  } else {
    for (int i = 0; i < kFingerCount; ++i) step_finger(i, time_s, travel);
  }
  failed_ = false;
  solved_last_tick_ = false;
  for (const FingerSample& f : sample_.fingers)
    solved_last_tick_ = solved_last_tick_ || f.newton_iterations > 0;
  return sample_;
}

void GripperTwin::step_finger(int i, double time_s, double travel) {
  const double radius = 0.5 * grasp_.diameter_mm;
  const Eigen::Vector2d centre_plane(0.0, placement_.centre_height_mm);
  {
    Finger& f = *fingers_[static_cast<size_t>(i)];
    FingerSample& out = sample_.fingers[static_cast<size_t>(i)];
    // Holding, the sleeve stands still: the linkage's root-find is skipped.
    if (!f.has_travel || travel != f.last_travel_mm) {
      f.last_angle_rad = angle_for_travel_rad(f.linkage, travel);
      f.last_travel_mm = travel;
      f.has_travel = true;
    }
    out.angle_rad = f.last_angle_rad;
    // A compliant object's surface sits back by the give it had (docs/twin.md
    // "Compliant object"), carried on like the finger's state in proportion
    // to this tick's turn; a rigid one's give stays exactly 0.
    f.give_previous_mm = f.give_mm;
    if (f.give_mm > 0.0 && f.last_step_rad != 0.0 && f.has_previous) {
      const double turn = out.angle_rad - f.previous_angle;
      f.give_mm = std::max(0.0, f.give_mm + f.last_give_step_mm * turn / f.last_step_rad);
    }
    const Eigen::Vector2d centre =
        plane_to_finger(f.linkage, out.angle_rad, centre_plane) + f.give_mm * f.give_dir;
    if (!f.has_previous) f.previous_centre = centre;
    if (!f.has_previous) f.previous_angle = out.angle_rad;
    f.contact.set_circle(f.previous_centre, centre, radius, f.previous_angle, out.angle_rad);
    out.newton_iterations = 0;
    const double step_rad = out.angle_rad - f.previous_angle;  // this tick's turn
    // The object's pose in the finger frame is a function of the finger's
    // angle: if that did not change and neither did the stick state, the last
    // equilibrium is this tick's too (a solve would start there, pass the
    // convergence test at once and return it unchanged).
    const bool unchanged = f.has_previous && !f.at_rest && step_rad == 0.0 &&
                           centre == f.previous_centre && !f.stick_changed;
    bool clear = false;  // at rest and off the object
    if (f.at_rest) {
      f.clearance_bound_mm -= (centre - f.previous_centre).norm();
      if (f.clearance_bound_mm <= 0.0) f.clearance_bound_mm = f.contact.clearance_mm(f.data.q);
      clear = f.clearance_bound_mm > 0.0;
    }
    if (!unchanged && !clear) {
      // Start Newton from the last contact equilibrium carried on along the
      // last two, in proportion to this tick's turn of the finger (so the
      // start neither overshoots when the closing decelerates nor moves at
      // all when it stops); if that start fails, start again from the last
      // equilibrium itself.
      f.q_scratch = f.data.q;
      const bool extrapolate = f.last_in_contact && !f.at_rest && f.last_step_rad != 0.0;
      if (extrapolate) f.data.q += (step_rad / f.last_step_rad) * (f.q_scratch - f.q_last);
      NewtonReport r = solve_static(f.frame, f.data, f.zero_load, 1, solver_options_,
                                    {&f.rope_term, &f.contact});
      if (!r.converged && extrapolate) {
        f.data.q = f.q_scratch;
        const int spent = r.iterations;
        r = solve_static(f.frame, f.data, f.zero_load, 1, solver_options_,
                         {&f.rope_term, &f.contact});
        r.iterations += spent;
      }
      f.q_last = f.q_scratch;
      f.last_step_rad = step_rad;
      if (!r.converged) {
        throw GraspFailure("twin: finger " + std::to_string(i + 1) + " at t = " + fmt(time_s) +
                           " s, travel " + fmt(travel) + " mm: no equilibrium (" + r.reason + ")");
      }
      out.newton_iterations = r.iterations;
    }
    Eigen::Vector2d final_centre = centre;
    if (grasp_.object_stiffness_n_per_mm > 0.0 && !clear)
      final_centre =
          settle_give(f, centre, radius, out.angle_rad, i, time_s, &out.newton_iterations);
    // The forces of the equilibrium just found, then the stick anchors and
    // friction cones for the next tick (a Tresca step per tick, docs/twin.md).
    const ContactResult contact = f.contact.evaluate(f.data.q);
    f.stick_changed = f.contact.commit(f.data.q).changed;
    f.previous_centre = final_centre;
    f.previous_angle = out.angle_rad;
    f.has_previous = true;
    f.last_in_contact = contact.in_contact && !f.at_rest;
    f.at_rest = !contact.in_contact;
    if (!f.at_rest) f.clearance_bound_mm = -1.0;
    out.in_contact = contact.in_contact;
    out.object_give_mm = f.give_mm;
    out.force_lever_mm = 0.0;
    if (contact.in_contact && contact.force_n > 0.0) {
      // Finger frame, origin at the pivot: |c × d| for the centre c and the
      // force's unit direction d.
      const Eigen::Vector2d d = contact.force_on_finger_n / contact.force_n;
      out.force_lever_mm = std::fabs(final_centre.x() * d.y() - final_centre.y() * d.x());
    }
    out.true_force_n = contact.force_n;
    out.true_position_s_mm = contact.in_contact ? contact.position_s_mm : 0.0;
    out.rope_change_mm = model::rope_length_mm(f.rope, f.mesh, f.data.q) - f.rest_rope_mm;
    out.adc_code = f.angle.read(out.rope_change_mm);
    out.reference_force_n = f.reference.read(out.true_force_n);
  }
}

Eigen::Vector2d GripperTwin::settle_give(Finger& f, const Eigen::Vector2d& centre, double radius,
                                         double angle_rad, int finger, double time_s,
                                         int* iterations) {
  // The object is a rigid surface on a spring of stiffness k in series with
  // the finger: find the give δ with δ = F(δ)/k. Newton on g(δ) = δ − F(δ)/k
  // with dF/dδ = −s, s the finger's own stiffness there, measured from the
  // iterates (secant) and carried to the next tick.
  //
  // With friction the force's direction can alternate between two values
  // from one give to the next (stick and slip of the regularised friction
  // as the circle moves along it; docs/twin.md "Compliant object"), and the
  // give never settles along either. So with friction the direction is
  // the force's at the tick's first iterate, held for the tick (like the
  // friction's cones, it follows the force from tick to tick); without, it
  // is held at the mean of the last two after 8 iterations (a frictionless
  // give settles in at most 5 in the paper's grasps). Along a held direction δ is a scalar
  // root: g(δ) = δ − |F(δ)|/k rises with δ but has kinks where friction
  // sticks (dF/dδ is then the friction's stick stiffness, thousands of
  // N/mm), so Newton gives way to a bracket: the last tick's stiffness, the
  // step doubled while g keeps its sign, then regula falsi (Illinois).
  const bool friction = f.contact.friction_coefficient() > 0.0;
  const int free_direction_iterations = friction ? 1 : 8;
  constexpr int kMaxIterations = 80;
  constexpr double kMaxGiveStepMm = 0.25;  // a step the finger's Newton starts near
  constexpr int kMaxGiveHalvings = 6;
  const double k = grasp_.object_stiffness_n_per_mm;
  const Eigen::Vector2d nominal = centre - f.give_mm * f.give_dir;
  Eigen::Vector2d at = centre;
  double last_give = -1.0, last_force = 0.0;
  Eigen::Vector2d last_dir = f.give_dir;
  const double slope_in = f.give_slope_n_per_mm;  // from the last tick's settled give
  // The bracket along the held direction: g(below) < 0 < g(above).
  double below = 0.0, g_below = 0.0, above = 0.0, g_above = 0.0;
  bool has_below = false, has_above = false;
  int same_side = 0;    // Illinois: iterates in a row on one side (sign, count)
  double expand = 1.0;  // the step's growth while nothing brackets the root
  // −dF/dδ between the last iterate and this one.
  const auto secant = [&](double force) { return -(force - last_force) / (f.give_mm - last_give); };
  for (int it = 0; it < kMaxIterations; ++it) {
    const ContactResult r = f.contact.evaluate(f.data.q);
    const double force = r.in_contact ? r.force_n : 0.0;
    const bool held = it >= free_direction_iterations;
    if (!held) {
      last_dir = f.give_dir;
      if (force > 0.0) f.give_dir = -r.force_on_finger_n / r.force_n;
      if (last_give >= 0.0 && std::fabs(f.give_mm - last_give) > 1e-6) {
        const double s = secant(force);
        if (s > 1e-6 && std::isfinite(s)) f.give_slope_n_per_mm = s;
      }
    }
    const double g = f.give_mm - force / k;
    // The solver's own force tolerance (10⁻⁵ N, relative above 1 N): the
    // spring and the contact agree as well as the equilibrium itself holds.
    if (std::fabs(g) * k <= 1e-5 * std::max(1.0, force)) {
      f.last_give_step_mm = f.give_mm - f.give_previous_mm;
      // Along a held direction, the secant of the last two iterates (both
      // along it) is the stiffness the next tick starts from (within what a finger can be:
      // a stuck anchor's stiffness, thousands of N/mm, would stall it).
      if (it > free_direction_iterations && std::fabs(f.give_mm - last_give) > 1e-6) {
        const double s = secant(force);
        if (s > 1e-3 && s < 1e3) f.give_slope_n_per_mm = s;
      }
      return at;
    }
    if (it == free_direction_iterations && !friction) {
      // Frictionless, still unsettled: hold the mean of the last two.
      const Eigen::Vector2d mean = f.give_dir + last_dir;
      if (mean.norm() > 0.0) f.give_dir = mean.normalized();
      // Secants across an alternating direction measure the alternation,
      // not the finger: the chord steps start from this tick's first.
      f.give_slope_n_per_mm = slope_in;
    }
    double next_give = std::max(0.0, f.give_mm - g / (1.0 + f.give_slope_n_per_mm / k));
    if (held && it > free_direction_iterations) {  // an iterate along the held direction
      const int side = g > 0.0 ? 1 : -1;
      same_side = (same_side * side > 0) ? same_side + side : side;
      if (g > 0.0) {
        above = f.give_mm;
        g_above = g;
        has_above = true;
        if (same_side >= 2) g_below *= 0.5;
      } else {
        below = f.give_mm;
        g_below = g;
        has_below = true;
        if (same_side <= -2) g_above *= 0.5;
      }
      if (has_below && has_above) {
        next_give = below - g_below * (above - below) / (g_above - g_below);
        if (!(next_give > below && next_give < above)) next_give = 0.5 * (below + above);
      } else {
        // Not bracketed yet: the chord step, doubled each time g keeps its sign.
        const double step = -g / (1.0 + slope_in / k);
        next_give = std::max(0.0, f.give_mm + expand * step);
        expand *= 2.0;
        if (has_above && next_give <= 0.0) next_give = 0.5 * above;
      }
    }
    last_give = f.give_mm;
    last_force = force;
    // A step the finger's Newton cannot follow (friction holding the flank
    // as the circle moves) is halved, from the state before it.
    double step =
        std::clamp(next_give, f.give_mm - kMaxGiveStepMm, f.give_mm + kMaxGiveStepMm) - last_give;
    f.q_give = f.data.q;
    for (int halving = 0;; ++halving) {
      f.give_mm = last_give + step;
      const Eigen::Vector2d next = nominal + f.give_mm * f.give_dir;
      f.contact.set_circle(at, next, radius, angle_rad, angle_rad);
      const NewtonReport rep = solve_static(f.frame, f.data, f.zero_load, 1, solver_options_,
                                            {&f.rope_term, &f.contact});
      *iterations += rep.iterations;
      if (rep.converged) {
        at = next;
        break;
      }
      if (halving == kMaxGiveHalvings) {
        throw GraspFailure("twin: finger " + std::to_string(finger + 1) + " at t = " + fmt(time_s) +
                           " s: no equilibrium with the object's give " + fmt(f.give_mm) + " mm (" +
                           rep.reason + ")");
      }
      f.data.q = f.q_give;
      step *= 0.5;
    }
  }
  throw GraspFailure("twin: finger " + std::to_string(finger + 1) + " at t = " + fmt(time_s) +
                     " s: the compliant object's give did not settle");
}

TrapezoidMove::TrapezoidMove(double steps_per_mm, double speed, double acceleration)
    : max_speed_(speed * steps_per_mm), acceleration_(acceleration * steps_per_mm) {}

void TrapezoidMove::stop_soon() {
  stopping_ = true;
}

long TrapezoidMove::advance(double dt, long target) {
  // As the firmware's TrapezoidProfile (src/firmware/core/motion_profile.cpp):
  // at most the speed from which it stops in the distance left, stepping
  // down by a·dt a tick, this tick's step included.
  const double remaining = static_cast<double>(target) - position_;
  const double dv = acceleration_ * dt;
  double want = 0.0;
  if (!stopping_ && remaining > 0.0) {
    const double half = 0.5 * dv;
    want = std::min(max_speed_, std::sqrt(half * half + 2.0 * acceleration_ * remaining) - half);
  }
  speed_ = speed_ < want ? std::min(want, speed_ + dv) : std::max(want, speed_ - dv);
  position_ = std::min(position_ + speed_ * dt, static_cast<double>(target));
  if (position_ >= target) speed_ = 0.0;
  return position();
}

GraspRun simulate_grasp(const model::GripperConfig& config, const GraspCase& grasp,
                        int solver_threads) {
  GripperTwin twin(config, grasp, solver_threads);
  GraspRun run;
  run.placement = twin.placement();
  run.contact_s_mm = twin.contact_s_mm();
  for (int i = 0; i < kFingerCount; ++i) run.truths[static_cast<size_t>(i)] = twin.truth(i);
  const double steps_per_mm = microsteps_per_mm(config.drive);
  const long target = static_cast<long>(std::floor(config.linkage.max_travel_mm * steps_per_mm));
  TrapezoidMove move(steps_per_mm, config.grasp.closing_speed_mm_per_s,
                     config.grasp.acceleration_mm_per_s2);
  const double dt = 1.0 / config.grasp.control_rate_hz;
  double stopped_at = -1.0;
  const double closing_time =
      config.linkage.max_travel_mm / config.grasp.closing_speed_mm_per_s +
      config.grasp.closing_speed_mm_per_s / config.grasp.acceleration_mm_per_s2;
  // Every tick is kept (GraspRun::samples): bound them before the run, not
  // after memory is gone or the count has overflowed.
  const double ticks = (closing_time + config.grasp.hold_s + 1.0) / dt;
  if (!(ticks <= static_cast<double>(kMaxGraspTicks))) {
    const auto g = [](double v) {
      char text[32];
      std::snprintf(text, sizeof text, "%.4g", v);
      return std::string(text);
    };
    throw std::invalid_argument(
        "a grasp of " + g(closing_time + config.grasp.hold_s) + " s at " +
        g(config.grasp.control_rate_hz) +
        " Hz (grasp.closing_speed_mm_per_s = " + g(config.grasp.closing_speed_mm_per_s) +
        ", grasp.acceleration_mm_per_s2 = " + g(config.grasp.acceleration_mm_per_s2) +
        ", grasp.hold_s = " + g(config.grasp.hold_s) +
        ", grasp.control_rate_hz = " + g(config.grasp.control_rate_hz) + ") would take " +
        g(ticks) + " control ticks: expected at most " + std::to_string(kMaxGraspTicks));
  }
  const long max_ticks = static_cast<long>(ticks);
  // Reserved once: growing the vector tick by tick copied every sample kept
  // so far at each doubling (3 % of a grasp's time, with its page faults).
  // The bound is the closing's worst case, about twice a grasp: capped so
  // that a long grasp grows past it instead of reserving it all at once.
  run.samples.reserve(static_cast<size_t>(std::min(max_ticks, 1L << 15)));
  for (long tick = 0; tick < max_ticks; ++tick) {
    const double t = tick * dt;
    const long position = move.advance(dt, target);
    const TwinSample& s = twin.step(t, position);
    run.samples.push_back(s);
    double mean_force = 0.0;
    bool any_contact = false;
    for (const FingerSample& f : s.fingers) {
      mean_force += f.true_force_n / kFingerCount;
      any_contact = any_contact || f.in_contact;
      run.newton_iterations += f.newton_iterations;
    }
    if (run.first_contact_tick < 0 && any_contact) run.first_contact_tick = tick;
    if (run.force_reached_tick < 0 && mean_force >= config.grasp.final_force_n) {
      run.force_reached_tick = tick;
      move.stop_soon();
    }
    if (run.force_reached_tick >= 0 && move.speed_steps_per_s() == 0.0) {
      if (stopped_at < 0.0) stopped_at = t;
      if (t - stopped_at >= config.grasp.hold_s) return run;
    }
    if (run.force_reached_tick < 0 && position >= target) {
      throw GraspFailure(
          "the object was not gripped to " + fmt(config.grasp.final_force_n, 2) +
          " N per finger within linkage.max_travel_mm = " + fmt(config.linkage.max_travel_mm) +
          " mm of sleeve travel (mean force reached " + fmt(mean_force, 2) + " N)");
    }
  }
  throw std::runtime_error("the grasp did not finish within " + std::to_string(max_ticks) +
                           " control ticks");
}

}  // namespace ropegrip::twin
