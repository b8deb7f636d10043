// Contact detection and force sensing from what the MCU sees: the stepper's
// microstep count and one angle-sensor ADC code per finger, once per control
// tick, plus the SensingTables (docs/sensing.md). Runs unchanged on the
// STM32F103 and on the host: the per-tick path in integers (fixed_point.hpp),
// the fits and the table-derived values in float; no heap, no exceptions,
// bounded work per update. GripperSensing runs the fits as background work
// beside the tick, in bounded steps, and takes their results in at a fixed
// later update (docs/sensing.md §8).
#pragma once

#include <cstdint>

#include "ropegrip/sensing/fixed_point.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::sensing {

// The paper's three grasp moments (Fig. 4): initial (a), first contact (b),
// completion (c); kApproach is the free motion between a and b.
enum class GraspMoment : std::uint8_t { kInitial = 0, kApproach, kContact, kComplete };
const char* to_string(GraspMoment moment);

enum EstimateFlag : std::uint8_t {
  kFlagNone = 0,
  kFlagLocationPending = 1 << 0,  // too little travel since contact: the prior location is used
  kFlagNotObservable = 1 << 1,    // the rope cannot tell the location apart here (blind spot)
  kFlagPoorFit = 1 << 2,          // the rigid-object response does not fit (soft object?)
  kFlagBeyondTable = 1 << 3,      // the signal is past the table's largest level
  kFlagNotEstimated = 1 << 4,     // this method is not run (GripperSensing::run_paper_method)
};

struct ContactEstimate {
  float force_n = 0.0f;
  float position_s_mm = 0.0f;       // current contact position, arc length from the tip
  float first_contact_s_mm = 0.0f;  // where the contact began (model method), or the node's s
  std::int16_t node_id = 0;         // nearest contact node (0: no contact)
  float confidence = 0.0f;          // 0 … 1
  std::uint8_t flags = kFlagNone;
};

// The object's own give under the finger (docs/sensing.md §7): what the
// finger turned beyond what a rigid object at the fitted location needs for
// the same rope levels, per newton, along the contact normal.
struct ObjectEstimate {
  std::uint8_t levels = 0;  // rope levels the fit used; 0: no estimate yet
  float compliance_mm_per_n =
      0.0f;                     // give per newton (≈ 0 for a rigid object; may be < 0 by noise)
  float sigma_mm_per_n = 0.0f;  // its standard error
};

// What the fit's own standard error does not hold: the rigid tables' error
// for an object that is not the tables' circle or touches near the base. A
// standard error of kObjectModelSigmaMmPerN plus kObjectModelRelativeSigma
// of the compliance, from the twin grid in docs/sensing.md §7 (twice it
// covers every rigid-object reading there, up to 0.030 mm/N).
constexpr float kObjectModelSigmaMmPerN = 0.015f;
constexpr float kObjectModelRelativeSigma = 0.08f;

// The whole standard error of a compliance estimate: its scatter and the
// model's error (above), in quadrature.
float object_total_sigma_mm_per_n(const ObjectEstimate& e);

// Stiffness from a compliance estimate: 1 / compliance, or 0 (rigid, or
// stiffer than the estimate can resolve) when the compliance is not clearly
// above zero (not more than twice its whole standard error).
float object_stiffness_n_per_mm(const ObjectEstimate& e);

// For an estimate read as rigid: the stiffness it is surely above, 1 / (C +
// 2 σ_total), with C below zero taken as 0 (noise or bias, not more than
// rigid).
float object_stiffer_than_n_per_mm(const ObjectEstimate& e);

// One object under several fingers: the inverse-variance weighted mean of
// the estimates that have one (levels > 0); levels is their smallest.
ObjectEstimate combine_object_estimates(const ObjectEstimate* estimates, int count);

struct FingerReadout {
  GraspMoment moment = GraspMoment::kInitial;
  bool contact = false;
  // The smoothed ADC change since the free baseline (2^-14 count) and the
  // finger's turn since contact (2^-30 rad): diagnostics no port reads, so
  // the tick stores them as they are and a reader converts.
  std::int32_t rope_q14 = 0;
  std::int32_t turn_q30 = 0;
  float rope_counts() const { return fixed::scaled_to_float<14>(rope_q14); }
  float turn_since_contact_rad() const { return fixed::scaled_to_float<30>(turn_q30); }
  std::uint32_t contact_time_us = 0;   // moment b
  std::uint32_t complete_time_us = 0;  // moment c (0 until reached)
  ContactEstimate paper;
  ContactEstimate model;
  ObjectEstimate object;
};

// Angles in integers: kAngleUnitsPerRad units a radian (6·10⁻⁸ rad each).
inline constexpr int kAngleShift = 24;

// Microsteps → nominal finger angle, through the nominal backlash and the
// tabulated slider-crank; one per gripper (the sleeve drives all fingers).
// In integers (docs/qemu.md §4): the travel in 1/256 microstep, the angle in
// 2^-kAngleShift rad.
class DriveTracker {
 public:
  void reset();
  // The finger angle for the commanded microstep position (nothing to do
  // while the position holds).
  void update(const SensingTables& tables, std::int32_t microsteps);
  // The constants derived from the tables (done by the first update if not
  // before; reset() forgets them, for tables replaced in place).
  void prepare(const SensingTables& t);
  // In float where it is read (the tick uses the units).
  float finger_angle_rad() const { return fixed::scaled_to_float<kAngleShift>(angle_units_); }
  std::int32_t finger_angle_units() const { return angle_units_; }
  bool moving() const { return moving_; }
  bool has_moved() const { return has_moved_; }

 private:
  bool started_ = false;
  bool angle_current_ = false;  // angle_units_ is for the position and tables of the last update
  bool moving_ = false;
  bool has_moved_ = false;
  std::int32_t last_microsteps_ = 0;
  std::int64_t link_travel_ = 0;              // after the play, 1/256 microstep
  const SensingTables* scale_for_ = nullptr;  // the tables the constants below are for
  std::int64_t backlash_ = 0;                 // 1/256 microstep
  // The linkage table's index in 1/65536 of a point: (travel · index_multiplier) >> index_shift.
  std::int64_t index_multiplier_ = 0;
  int index_shift_ = 0;
  std::int32_t angle_table_[kMaxLinkagePoints] = {};  // finger_angle_rad, angle units
  std::int32_t angle_units_ = 0;
};

// Exponentially weighted least-squares line y(x), read at the newest x: no
// lag on a straight signal, a plain average while x holds still. In
// integers (docs/qemu.md §4): x in 2^-30 rad (|x| < 2^30), y in 2^-14
// counts (|y| < 2^30), the weight in Q8, the gain 1/weight in Q24 and the
// slope in Q24.
struct LineSmoother {
  std::uint32_t weight_q8 = 0;  // Σ decay^age; 0: no reading yet
  std::uint32_t gain_q24 = 0;   // 1 / weight
  std::int32_t mean_x = 0, mean_y = 0;
  std::uint64_t cxx = 0;       // weighted variance of x
  std::int64_t cxy = 0;        // weighted covariance
  std::int32_t slope_q24 = 0;  // cxy / cxx (regularised), y units per x unit
  // One reading; decay_q30 = 1 − 1/window.
  void add(std::int32_t x, std::int32_t y, std::uint32_t decay_q30);
  // The line at x, within the y range ±2^30 (inline: two a finger a tick).
  std::int32_t at(std::int32_t x) const {
    constexpr std::int64_t kLimit = 1 << 30;
    const std::int32_t run = x - mean_x;  // |x|, |mean_x| < 2^30: one 32×32 multiply
    const std::int64_t v = mean_y + ((static_cast<std::int64_t>(slope_q24) * run) >> 24);
    return static_cast<std::int32_t>(v > kLimit ? kLimit : (v < -kLimit ? -kLimit : v));
  }
  // The weight is at least 4 (a line through fewer readings is mostly noise).
  bool readable() const { return weight_q8 >= 4 * 256; }
  float weight() const;    // Σ decay^age
  float cxx_rad2() const;  // cxx in rad²
  float slope_counts_per_rad() const;
};

class GripperSensing;

// Intervals 1 … kPendingIntervals (between the first levels), whose
// weights are derived with the tables: the read-out before the fit is on
// them while the first fit comes in (below the first level it needs none).
inline constexpr int kPendingIntervals = 3;
// Before the location fit, on the interval the signal is in: the Lagrange
// weights of the two quadratics a column there may be on (first levels
// below − 1 and below − 2), as integer quadratics in the signal (Q20,
// against 1/256 count from the interval's start; docs/sensing.md §4 item 4).
struct PendingBasis {
  std::int8_t below = -1;           // −1: none
  std::int8_t first[2] = {-1, -1};  // −1: no such quadratic
  std::int32_t start_line = 0;      // the interval's start, line units (2^-14 count)
  std::int32_t width_q8 = 0;        // its width, 1/256 count
  fixed::IntegerQuadratic weight[2][3];
};

// The sensing's background work (docs/sensing.md §8), by kind: for the
// cost reports.
enum class FitWork : std::uint8_t { kNone = 0, kLocationFit, kReadout, kObjectSweep };
const char* to_string(FitWork work);

// What one GripperSensing::background_step ran.
struct BackgroundStep {
  FitWork work = FitWork::kNone;  // kNone: nothing was waiting
  bool finished = false;          // the step finished its job
};

// Updates from the update that asks for a background job to the one that
// takes its result in: the same in the SIL, under QEMU and on the board,
// so that all three compute the same bit for bit (docs/sensing.md §8). A
// location fit (about 60 k instructions, in steps of at most 15 k) has two
// ticks' spare time on the STM32F103; an object sweep (39 pairs of 12 k) 32.
inline constexpr std::uint32_t kFitLatencyUpdates = 2;
inline constexpr std::uint32_t kObjectSweepLatencyUpdates = 32;

// Up to this many fits (best first), weighted by their likelihood: the
// force is their weighted mean where the rope cannot yet tell the location
// apart.
inline constexpr int kHypotheses = 4;
struct FitHypotheses {
  std::uint8_t count = 0;
  float column[kHypotheses] = {};
  float weight[kHypotheses] = {};
};

// The object fit's sweep over the column pairs (docs/sensing.md §7): one
// pair a step over the first `levels` level turns.
struct ObjectSweep {
  std::int8_t next_pair = -1;  // −1: none running
  std::uint8_t levels = 0;
  float best_var = 0.0f;
  ObjectEstimate best;
  void start(std::uint8_t level_count);
  // One pair; true when it was the last.
  bool step(const SensingTables& t, const std::int32_t* level_phi);
};

class FingerSensing {
 public:
  void reset();
  friend struct FingerSensingTestAccess;  // the tests check the paper method's node search
  const FingerReadout& update(const SensingTables& tables, const DriveTracker& drive,
                              std::uint16_t adc_code, std::uint32_t time_us);
  const FingerReadout& readout() const { return out_; }

 private:
  friend class GripperSensing;
  // The model read-out after the fit on one interval between levels: force
  // (2^-20 N) and position (2^-16 mm) as quadratics in the signal, in 1/256
  // count from the lower level.
  struct Readout {
    std::int8_t below = -1;  // levels below the signal it is for (−1: none)
    std::int32_t start_line = 0;
    std::int32_t width_q8 = 0;  // the interval's width: the read-out stays within it
    fixed::IntegerQuadratic force, position;
    std::uint8_t flags = kFlagNone;
  };
  // A location fit's result.
  struct LocationFit {
    float column = 0.0f;  // first-contact position, column units
    float first_contact_s_mm = 0.0f;
    std::uint8_t fit_levels = 0;  // levels the fitted pair of columns reaches
    float chi = 0.0f, sigma_s_mm = 0.0f, confidence = 0.0f;
    FitHypotheses hypotheses;
    std::uint8_t flags = kFlagNone;  // not observable
    bool poor = false;               // χ > 5
  };
  // The location fit over the column pairs, a pair a step, on the
  // finger's first `levels` level_phi_ (written once a contact; a result
  // for an ended contact is dropped) and its own copy of the slope.
  struct LocationFitJob {
    std::uint8_t levels = 0;
    float slope_counts_per_rad = 0.0f;  // |the rope line's slope| when asked
    std::int8_t next_pair = 0;
    std::int8_t best_j = -1;
    std::uint64_t best_sse = 0;  // n × the residual, fit units² (the solve's)
    float best_u = 0.0f;
    std::uint64_t best_spread = 0;  // n × Σ(Δ − Δ̄)², table units²
    std::uint8_t count = 0;
    std::uint64_t hyp_sse[kHypotheses] = {};
    float hyp_column[kHypotheses] = {};
    // One pair; false when every pair has been fitted.
    bool step(const SensingTables& t, const std::int32_t* phi);
    // The result from the pairs; false if no pair reaches the levels.
    bool finish(const SensingTables& t, float level_sigma_counts, LocationFit* fit) const;
  };
  // Values derived from the tables alone, used on every tick in contact: the
  // smoothers' decays and the paper method's per-node constants (no division
  // on the tick). GripperSensing keeps one for all fingers; a FingerSensing
  // used on its own derives them per update (same values, same results).
  struct Derived {
    std::uint32_t line_decay_q30 = 0;  // 1 − 1/W
    float gate_counts = 0.0f;          // the glitch gate
    float level_sigma_counts = 0.0f;   // a smoothed reading's scatter (the fit)
    float onset_sigma_scale = 0.0f;    // 2 · noise · 2^42 (onset_window)
    // The read-out before the fit: the weights on intervals 1 … kPendingIntervals.
    PendingBasis pending[kPendingIntervals];
    std::int32_t gate_q8 = 0;                  // the same, 1/256 count
    std::int32_t gate_line = 0;                // the same, line units (2^-14 count)
    std::int32_t threshold_q8 = 0;             // detect_threshold_counts, 1/256 count
    std::int32_t release_line = 0;             // half of it, line units
    std::int32_t level_line[kMaxLevels] = {};  // level_counts, line units
    // Between neighbouring nodes, floor((s_i + s_i+1) / 2), 2^-16 mm: the nearest node.
    std::int32_t node_mid[kMaxContactNodes - 1] = {};
    float rope_mm_per_count = 0.0f;  // rope_sign / counts_per_rope_mm
    float inv_spacing_mm = 0.0f;     // 1 / the paper's node spacing
    // The paper method in integers (estimate_paper): per node, linear maps
    // of the signal (line units) to its force (2^-20 N), its top's turn
    // (2^-30 rad), the tip's displacement (2^-20 mm) and Eq. 6's force
    // (2^-20 N): value = (coefficient · signal) >> shift, a shift a node.
    std::int32_t paper_force[kMaxContactNodes] = {};
    std::int32_t paper_turn[kMaxContactNodes] = {};
    std::int32_t paper_dx[kMaxContactNodes] = {};
    std::int32_t paper_dy[kMaxContactNodes] = {};
    std::int32_t paper_eq6[kMaxContactNodes] = {};
    std::uint8_t paper_force_shift[kMaxContactNodes] = {}, paper_turn_shift[kMaxContactNodes] = {},
                 paper_tip_shift[kMaxContactNodes] = {}, paper_eq6_shift[kMaxContactNodes] = {};
    // To the tip, and the tip at rest, in 2^-20 mm (within 2048 mm:
    // check_tables refuses a finger longer than 2000 mm).
    std::int32_t paper_distance[kMaxContactNodes] = {};
    std::int32_t tip_x = 0, tip_y = 0;
    // A mismatch (2^-20 mm) over the node spacing in Q24: (m · c) >> shift.
    std::uint32_t paper_confidence_per_mismatch = 0;
    std::uint8_t paper_confidence_shift = 0;
    // 1 + tables.finger_force_correction[i], and whether any is not 1 (the
    // product is skipped for uncalibrated tables).
    float force_scale[kFingerCount] = {};
    std::int32_t force_scale_q24[kFingerCount] = {};  // the same, Q24
    bool force_corrected = false;
    void prepare(const SensingTables& t);
  };
  const FingerReadout& update(const SensingTables& tables, const Derived& derived,
                              const DriveTracker& drive, std::uint16_t adc_code,
                              std::uint32_t time_us);
  void start_contact(const SensingTables& t, std::int32_t angle_units, std::uint32_t time_us);
  void smooth(const Derived& d, std::int32_t x, std::int32_t y);
  void record_levels(const SensingTables& t, const Derived& d, std::int32_t x);
  // Whether a new level asks for a location fit now; if so, *job is set up.
  bool wants_location_fit(LocationFitJob* job);
  void take_location_fit(const LocationFit& fit);
  void take_readout(const Readout& readout);
  // Whether the object fit wants a sweep now (fitted, the drive still, new levels).
  bool wants_object_sweep(const SensingTables& t, bool drive_moving) const;
  void take_object_sweep(const SensingTables& t, const ObjectSweep& sweep);
  // On a lone finger: the fits run in its update, at once.
  void fit_location_now(const SensingTables& t, const Derived& d);
  void step_object_fit_now(const SensingTables& t, bool drive_moving);
  // Before the fit: the onset turns (rotation units) the signal's slope so
  // far allows, and the first-contact position (column units) its value
  // alone gives; false while the line is too short to have a slope.
  struct OnsetWindow {
    std::int32_t low = 0, high = 0;  // rotation units, inclusive
    float column = 0.0f;
    bool second = false;  // the turns are those from level 0 to level 1
  };
  bool onset_window(const SensingTables& t, const Derived& d, OnsetWindow* window) const;
  // The interval between levels the smoothed signal is in (levels below
  // it), walked from interval `below`.
  int interval_from(const SensingTables& t, const Derived& d, int below) const;
  static void build_pending_basis(const SensingTables& t, const Derived& d, int below,
                                  PendingBasis* basis);
  void estimate_model(const SensingTables& t, const Derived& d);
  void estimate_model_pending(const SensingTables& t, const Derived& d);  // before the fit
  static int nearest_node_units(const SensingTables& t, const Derived& d, std::int32_t s, int from);
  static void build_readout(const SensingTables& t, const Derived& d, const FitHypotheses& h,
                            int below, Readout* readout);
  void estimate_paper(const SensingTables& t, const Derived& d, std::int32_t turn);
  void restart_paper_search(const SensingTables& t);  // as at a contact's start
  static std::uint32_t paper_node_mismatch(const Derived& d, int i, std::int32_t m,
                                           std::int32_t turn);

  FingerReadout out_;
  // Baseline of the free finger (counts relative to the first reading, so
  // that a wrapped code stays exact in float).
  bool has_first_ = false;
  std::uint16_t first_code_ = 0;
  std::int32_t baseline_q8_ = 0;   // 1/256 count
  std::int32_t baseline_sum_ = 0;  // the readings' code differences, counts
  std::uint32_t baseline_n_ = 0;
  std::uint8_t beyond_ = 0;  // consecutive readings beyond the threshold
  std::uint8_t inside_ = 0;  // consecutive readings back inside (release)
  std::int32_t beyond_angle_units_ = 0;
  std::uint32_t beyond_time_us_ = 0;
  std::uint16_t still_ = 0;  // readings with a still drive, in contact
  // Rope signal against finger angle: one local line (docs/sensing.md §1).
  LineSmoother line_;
  std::int32_t smoothed_line_ = 0;  // sign-corrected (positive when pressed), line units
  std::int32_t contact_angle_units_ = 0;
  std::int32_t last_level_x_ = 0;  // the turn and signal of the last reading (line units)
  std::int32_t last_smoothed_line_ = 0;
  // The turn since contact at which the smoothed signal first crossed each level.
  std::uint8_t levels_seen_ = 0;
  // Each level's crossing as the fits take it: the turn since level 0's,
  // in fit units (2·10⁻⁸ rad; 0 for level 0), and level 0's own (2^-30 rad).
  // Written once a contact: a background job reads them as they are.
  std::int32_t level_phi_[kMaxLevels] = {};
  std::int32_t first_level_turn_ = 0;
  float column_ = 0.0f;              // fitted first-contact position, in column units
  float first_contact_s_mm_ = 0.0f;  // column_ as an arc length
  std::uint8_t model_node_ = 0;      // the contact node nearest the model's position, last tick
  FitHypotheses hypotheses_;
  std::uint8_t fit_levels_ = 0;  // levels the fitted pair of columns reaches
  float sigma_s_mm_ = 0.0f;
  float fit_chi_ = 0.0f;
  float fit_confidence_ = 0.0f;         // the model method's confidence, from the last fit
  std::uint8_t fit_flags_ = kFlagNone;  // from the last fit: not observable
  bool fit_poor_ = false;               // the last fit's χ > 5 (flagged from the third level)
  // The model read-out after the fit (below −1: none; cleared by a contact).
  Readout readout_;
  std::int8_t pending_below_ = 0;    // the interval the read-out before the fit was last in
  std::int8_t readout_wanted_ = -1;  // the interval the signal is in, if readout_ is not for it
  bool fitted_ = false;
  // GripperSensing runs this finger's fits in the background (else they run
  // in the update).
  bool background_ = false;
  // Counts contacts and releases: a background result for an earlier one is
  // dropped.
  std::uint8_t generation_ = 0;
  bool fit_pending_ = false;              // a new level asks for the location fit
  ObjectSweep object_sweep_;              // a lone finger's sweep, a pair an update
  std::uint8_t object_swept_levels_ = 0;  // levels of the last finished sweep
  std::uint8_t paper_node_ = 0;           // index into tables.nodes
  // Each node's |FD − its distance to the tip| (mm) at its last refresh, the
  // paper method's node choice; infinite: no candidate (no press, or the
  // top has not turned yet). Refreshed one node a tick, in turn.
  std::uint32_t paper_mismatch_[kMaxContactNodes] = {};  // 2^-20 mm; kNoCandidate: none
  std::uint8_t paper_cursor_ = 0;                        // the next node to refresh
  std::int8_t paper_best_ = -1;                          // the least mismatch's node; −1: none
  std::uint32_t paper_best_mismatch_ = 0xFFFFFFFFu;
  // May refresh a node this update (GripperSensing: one finger an update).
  bool paper_turn_ = true;
  bool paper_method_ = true;         // GripperSensing::run_paper_method sets it each update
  bool paper_search_stale_ = false;  // off in this contact: the search restarts when on
  std::uint8_t paper_fresh_ = 0;     // nodes refreshed since a candidate first appeared
  float paper_confidence_ = 0.0f;
  std::uint32_t paper_confidence_for_ = 0;  // the mismatch paper_confidence_ is for
  std::uint8_t outliers_ = 0;               // readings in a row rejected by the glitch gate
  // Which finger this is (tables.finger_force_correction); GripperSensing sets it
  // each update, a FingerSensing on its own is finger 0.
  std::uint8_t finger_index_ = 0;
};

// Inlined (once a finger a tick): the call would be most of its cost.
__attribute__((always_inline)) inline int FingerSensing::nearest_node_units(const SensingTables& t,
                                                                            const Derived& d,
                                                                            std::int32_t s,
                                                                            int from) {
  // The nodes' s increase (check_tables): the nearest is found against the
  // midpoints from the last one, a compare or two a tick. Ties go to the
  // lower node (s <= floor((a + b) / 2) ⇔ 2s <= a + b for integers).
  const int count = t.node_count;
  if (count <= 1) return 0;
  int i = from < count ? (from > 0 ? from : 0) : count - 1;
  while (i > 0 && s <= d.node_mid[i - 1]) --i;
  while (i + 1 < count && s > d.node_mid[i]) ++i;
  return i;
}

class GripperSensing {
 public:
  void reset();
  // reset(), and the tables' derived constants computed now rather than in
  // the first update, so that no update pays for them (the firmware calls
  // it when it starts a grasp's baseline or is given new tables).
  void reset(const SensingTables& tables);
  // One control tick: the commanded microstep position and the three codes.
  void update(const SensingTables& tables, std::int32_t microsteps,
              const std::uint16_t (&adc_codes)[kFingerCount], std::uint32_t time_us);
  const FingerReadout& finger(int i) const { return fingers_[i].readout(); }
  const DriveTracker& drive() const { return drive_; }
  // The paper method (docs/sensing.md §3) beside the model method: on
  // unless turned off. Off, every finger in contact reports its paper
  // estimate as zeros flagged kFlagNotEstimated, and the model method's
  // results are the same bit for bit. The firmware turns it off: it sends
  // and acts on the model method's estimate only, and the paper method's
  // runs on the host from the same recorded codes (docs/qemu.md §4).
  void run_paper_method(bool on);
  bool runs_paper_method() const { return paper_method_; }
  // Background work (docs/sensing.md §8): one bounded step of the waiting
  // job (a location fit's pair, its finish with the read-out, a read-out,
  // an object sweep's pair; at most about 15 k instructions on the M3);
  // work == kNone when none waits. Call it in the tick's spare time; the
  // SIL, the QEMU image and the host tools run it until none waits after
  // every update.
  BackgroundStep background_step(const SensingTables& tables);
  void finish_background(const SensingTables& tables) {
    while (background_step(tables).work != FitWork::kNone) {
    }
  }
  bool background_waiting() const;
  // The tests reach the update count (it wraps after 49.7 days at 1 kHz).
  friend struct GripperSensingTestAccess;
  // Results an update had to wait for past their update (the board was
  // too busy to finish them in time: never in the SIL or under QEMU).
  std::uint32_t late_results() const { return late_results_; }

 private:
  void take_results(const SensingTables& tables);
  void ask_for_work(const SensingTables& tables);
  DriveTracker drive_;
  FingerSensing fingers_[kFingerCount];
  // Derived from *derived_for_ (reset() forgets it: tables replaced in place).
  const SensingTables* derived_for_ = nullptr;
  FingerSensing::Derived derived_;
  std::uint8_t object_turn_ = 0;   // the finger whose turn it is at the object fit
  std::uint8_t paper_turn_ = 0;    // the finger whose turn it is at the paper refresh
  std::uint8_t readout_turn_ = 0;  // the finger whose read-out request is looked at first (turns)
  std::uint32_t updates_ = 0;      // wraps (49.7 days at 1 kHz): compared by difference
  std::uint32_t late_results_ = 0;
  bool paper_method_ = true;  // a setting: reset() keeps it
  bool reached(std::uint32_t due) const { return static_cast<std::int32_t>(updates_ - due) >= 0; }
  // One location fit or read-out at a time, for one finger.
  struct FitJob {
    FitWork work = FitWork::kNone;  // kNone: free
    std::uint8_t finger = 0, generation = 0;
    bool pairs_done = false, done = false, fitted = false;
    std::uint32_t due = 0;  // the update that takes the result in
    std::int8_t below = 0;  // the interval the read-out is built for
    FingerSensing::LocationFitJob location;
    FingerSensing::LocationFit fit;
    FingerSensing::Readout readout;
  } fit_job_;
  // One object sweep at a time, on the finger's level_phi_.
  struct SweepJob {
    bool busy = false, done = false;
    std::uint8_t finger = 0, generation = 0;
    std::uint32_t due = 0;
    ObjectSweep sweep;
  } sweep_job_;
};

}  // namespace ropegrip::sensing
