// The geometrically nonlinear finger of the digital twin (DESIGN.md §2.3):
// co-rotational 2D Euler–Bernoulli frame elements on the refined FingerMesh.
// Derivation: docs/twin.md, "Co-rotational frame".
//
// Pinocchio-style: an immutable NonlinearFrameModel (reference geometry, DOF
// maps, the fixed sparse pattern of the free tangent and its symbolic
// factorisation) and a preallocated NonlinearFrameData (state, forces, tangent
// values, numeric factor). Assembly and factorisation into a data do not
// allocate.
//
// DOF layout as in the linear model: 3 per mesh node, (ux_mm, uy_mm, rz_rad),
// node-major, global directions. Forces in N, moments in N·mm.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <utility>
#include <vector>

#include "ropegrip/model/finger_mesh.hpp"
#include "ropegrip/model/frame_element.hpp"

namespace ropegrip::twin {

// ---------------------------------------------------------------------------
// Element

// Internal force (and, if `tangent` is not null, the consistent tangent
// ∂f/∂q_e) of one co-rotational frame element between reference positions
// xa0, xb0 for the global element displacements q_e = (ux_a, uy_a, rz_a, ux_b,
// uy_b, rz_b). Area and second moment come from `e`. Invariant (to round-off)
// under rigid motions of any size: rotations relative to the chord are
// wrapped to [−π, π], so turns of the whole element by any angle, several
// turns included, leave it unstrained.
void corotational_element(const model::MeshElement& e, const Eigen::Vector2d& xa0,
                          const Eigen::Vector2d& xb0, const model::Vector6d& q_e,
                          double youngs_modulus_mpa, model::Vector6d& internal_force,
                          model::Matrix6d* tangent);

// What the element needs of its reference state, computed once.
struct CorotationalReference {
  Eigen::Vector2d chord_mm = Eigen::Vector2d::Zero();  // xb0 − xa0
  double length_mm = 0.0;                              // l0
  double axial_stiffness_n_per_mm = 0.0;               // EA/l0
  double bending_stiffness_nmm = 0.0;                  // EI/l0
};

CorotationalReference corotational_reference(const model::MeshElement& e,
                                             const Eigen::Vector2d& xa0, const Eigen::Vector2d& xb0,
                                             double youngs_modulus_mpa);

// The same element from its precomputed reference (what the assembly uses).
void corotational_element(const CorotationalReference& reference, const model::Vector6d& q_e,
                          model::Vector6d& internal_force, model::Matrix6d* tangent);

// The element's local (co-rotated) deformations and stress resultants.
struct CorotationalLocalState {
  double length_mm = 0.0;        // current chord length l
  double chord_angle_rad = 0.0;  // β in (−π, π]
  double stretch_mm = 0.0;       // u_l = l − l0
  double theta_a_rad = 0.0;      // θ̄_a, node rotation relative to the chord, in [−π, π]
  double theta_b_rad = 0.0;
  double axial_force_n = 0.0;  // N, tension positive
  double moment_a_nmm = 0.0;   // M_a, M_b: local end moments
  double moment_b_nmm = 0.0;
};

CorotationalLocalState corotational_local_state(const model::MeshElement& e,
                                                const Eigen::Vector2d& xa0,
                                                const Eigen::Vector2d& xb0,
                                                const model::Vector6d& q_e,
                                                double youngs_modulus_mpa);

// ---------------------------------------------------------------------------
// Sparse LDLᵀ of a fixed pattern, without allocation after analyze().
//
// Eigen's SimplicialLDLT allocates a temporary in every factorize(), so the
// up-looking LDLᵀ (elimination tree + sparse triangular solves, Davis, "Direct
// Methods for Sparse Linear Systems", ch. 4) is done here on the upper
// triangle of a column-major matrix whose rows/columns are already in
// elimination order (the model renumbers the free nodes with AMD once). The
// analysis stores every row pattern of L, so factorize() walks fixed index
// lists. A pattern made of whole 3×3 blocks on (3I..3I+2, 3K..3K+2) (a node's
// three DOFs together, as the model numbers them) is factorised by blocks:
// A = L D Lᵀ with L unit block-lower and D block-diagonal (the scalar LDLᵀ
// in the same order, done with 3×3 operations), each pivot block kept as
// its inverse: from its adjugate, or from its own LDLᵀ where the
// determinant would lose digits; any other pattern entry by entry. No
// pivoting: an indefinite but nonsingular tangent factorises, and the number
// of negative pivots is its number of negative eigenvalues (Sylvester).
class SparseLdlt {
 public:
  // Symbolic analysis of the upper triangle (allocates; once).
  void analyze(const Eigen::SparseMatrix<double>& upper);
  // Numeric factorisation of a matrix with the analysed pattern. False if a
  // pivot is not finite or |D_kk| ≤ 1e-13·|A_kk| (singular to working
  // precision); failed_column() names it.
  bool factorize(const Eigen::SparseMatrix<double>& upper);
  // b ← A⁻¹ b.
  void solve_in_place(Eigen::Ref<Eigen::VectorXd> b) const;

  int size() const { return n_; }
  int negative_pivots() const { return negative_pivots_; }
  int failed_column() const { return failed_column_; }
  bool blocked() const { return blocked_; }  // factorised by 3×3 blocks
  // Nonzeros of L below its unit diagonal (scalar entries, either way).
  Eigen::Index factor_nonzeros() const;

  // The symbolic factorisation of an upper pattern (column starts `ap`, row
  // indices `ai`, n columns): L's column starts and row indices, and row k's
  // pattern in topological order with where each L(k, i) is stored.
  struct Symbolic {
    std::vector<int> lp, li, row_start, row_column, row_position;
  };

 private:
  bool factorize_blocked(const Eigen::SparseMatrix<double>& upper);

  int n_ = 0;
  int negative_pivots_ = 0;
  int failed_column_ = -1;
  bool factorized_ = false;
  bool blocked_ = false;
  Symbolic sym_;            // of the scalar pattern, or of the block pattern
  std::vector<double> lx_;  // values of L (unit diagonal not stored); 9 a block, column-major
  std::vector<double> d_;   // D; blocked: D_K⁻¹, 9 a block column
  std::vector<double> y_;   // scratch, all zero between calls (9 a block if blocked)
  // Blocked: for block column K, the blocks of A's upper triangle
  // a_row_[a_start_[K] .. a_start_[K+1]) and, 9 per block, the position in
  // valuePtr() of each entry (column-major; a diagonal block's lower entries
  // point at their upper mirror).
  std::vector<int> a_start_;
  std::vector<int> a_row_;
  std::vector<int> a_pos_;
};

// ---------------------------------------------------------------------------
// Model and data

struct NonlinearFrameModel {
  double youngs_modulus_mpa = 0.0;
  int node_count = 0;
  int dof_count = 0;
  int free_dof_count = 0;
  std::vector<Eigen::Vector2d> nodes_mm;  // reference positions
  std::vector<model::MeshElement> elements;
  std::vector<CorotationalReference> element_reference;  // per element
  std::vector<int> clamped_nodes;
  std::vector<int>
      clamped_dofs;  // global DOF ids of the supports (zero-displacement, or as set in data.q)
  // Free DOFs are numbered in elimination (AMD) order, not in global order.
  std::vector<int> free_index;  // global DOF → free DOF, or -1 if clamped
  std::vector<int> free_dofs;   // free DOF → global DOF

  // Node couplings (element ends, extra pairs, every node with itself) in CSR
  // form: the neighbours of node i are coupling_node[coupling_start[i] ..
  // coupling_start[i+1]), sorted. Each coupling c owns the 3×3 block
  // ∂r_i/∂q_j; block_value_index[9c + 3a + b] is the position of entry (a, b)
  // in the tangent's valuePtr(), or -1 (clamped DOF, or below the diagonal).
  std::vector<int> coupling_start;
  std::vector<int> coupling_node;
  std::vector<int> block_value_index;
  std::vector<std::array<int, 4>> element_blocks;  // couplings (a,a), (a,b), (b,a), (b,b)
  // Element i's tangent entries in the stored triangle: for t in
  // [element_scatter_start[i], element_scatter_start[i+1]), the entry at
  // 6·column + row of its 6×6 goes to valuePtr()[element_scatter_value[t]].
  std::vector<int> element_scatter_start;
  std::vector<int> element_scatter_local;
  std::vector<int> element_scatter_value;

  // Upper triangle of the free tangent in free-DOF numbering, all values 0:
  // the pattern every NonlinearFrameData copies.
  Eigen::SparseMatrix<double> tangent_pattern;

  // Coupling id of (node_i, node_j), or -1 if the pair is not in the pattern.
  int coupling(int node_i, int node_j) const;
};

// From the mesh's nodes, elements and clamped nodes. extra_node_couplings:
// node pairs (i, j) that later force terms (rope segments between waypoints
// on different nodes, contact) will couple; both (i, j) and (j, i) enter the
// pattern. Throws std::invalid_argument for a mesh that cannot be solved
// (bad indices, zero-length or mis-measured elements, no clamps, a node in no
// element, a stiffness at q = 0 that is not positive definite).
NonlinearFrameModel build_nonlinear_frame_model(
    const model::FingerMesh& mesh, double youngs_modulus_mpa,
    const std::vector<std::pair<int, int>>& extra_node_couplings = {});

struct NonlinearFrameData {
  explicit NonlinearFrameData(const NonlinearFrameModel& model);  // allocates everything, once

  Eigen::VectorXd q;               // all DOFs; the clamp entries are prescribed (normally 0)
  Eigen::VectorXd internal_force;  // all DOFs, f_int(q)
  Eigen::VectorXd residual;   // all DOFs, f_int − λ f_ext + Σ terms (free DOFs: out of balance)
  Eigen::VectorXd reactions;  // all DOFs; the residual at the clamps, 0 elsewhere
  Eigen::SparseMatrix<double> tangent;  // ∂r/∂q on the free DOFs: upper triangle, fixed pattern
  SparseLdlt factor;
  double max_local_rotation_rad = 0.0;  // max |θ̄| over the elements at the last assembly

  // Solver workspace (newton_solver.cpp).
  Eigen::VectorXd term_residual;  // all DOFs: the force terms' part of the residual
  Eigen::VectorXd correction;     // all DOFs: the last Newton correction, 0 at the clamps
  Eigen::VectorXd free_work;      // free DOFs
  Eigen::VectorXd q_iterate;      // all DOFs
  Eigen::VectorXd q_step_start;   // all DOFs
  Eigen::VectorXd q_previous;     // all DOFs: the converged state one increment back
};

// Sets q to zero (the undeformed, unloaded state).
void reset(NonlinearFrameData& data);

// Internal force (all DOFs) and, if with_tangent, the tangent values (free
// DOFs) at data.q. Without the tangent data.tangent keeps its values.
void assemble_internal(const NonlinearFrameModel& model, NonlinearFrameData& data,
                       bool with_tangent = true);

// Adds dense blocks to a tangent on node pairs of the model's pattern. A term
// adds its whole ∂r/∂q (both (i, j) and (j, i) blocks); only the upper
// triangle is stored, so the tangent must be symmetric. Entries on clamped
// DOFs are dropped (those DOFs are prescribed). A pair that is not in the
// pattern throws std::logic_error: declare it in build_nonlinear_frame_model.
class TangentAccumulator {
 public:
  TangentAccumulator(const NonlinearFrameModel& model, Eigen::SparseMatrix<double>& tangent);
  // One that keeps nothing: a residual-only evaluation. Terms may skip their
  // tangent work when !active().
  explicit TangentAccumulator(const NonlinearFrameModel& model);
  bool active() const { return values_ != nullptr; }

  // ∂r_i/∂q_j += block (3×3, rows: node_i's DOFs, columns: node_j's DOFs).
  void add_block(int node_i, int node_j, const Eigen::Matrix3d& block);
  // The 6×6 matrix on (q_i, q_j) stacked: its four blocks onto (i,i), (i,j), (j,i), (j,j).
  void add_pair(int node_i, int node_j, const model::Matrix6d& k);
  // The same with the couplings looked up once (pair_couplings), for terms
  // that add to the same node pairs at every evaluation.
  void add_coupled_block(int coupling, const Eigen::Matrix3d& block);
  void add_coupled_pair(const std::array<int, 4>& couplings, const model::Matrix6d& k);
  // NonlinearFrameModel::coupling of (i,i), (i,j), (j,i), (j,j); throws
  // std::logic_error naming the nodes if one is not in the tangent pattern.
  static std::array<int, 4> pair_couplings(const NonlinearFrameModel& model, int node_i,
                                           int node_j);

 private:
  const NonlinearFrameModel* model_;
  double* values_ = nullptr;
};

// A configuration-dependent force on the finger (contact, rope tension, ...).
// add() adds the term's part of the residual r = f_int − f_ext at (q, λ): an
// applied force g(q) adds −g to residual_full and −∂g/∂q to k. It runs in the
// Newton loop: it must not allocate.
struct ForceTerm {
  virtual ~ForceTerm() = default;
  virtual void add(const NonlinearFrameModel& model, const Eigen::VectorXd& q, double load_factor,
                   Eigen::VectorXd& residual_full, TangentAccumulator& k) = 0;
};

}  // namespace ropegrip::twin
