#include "ropegrip/twin/corotational_frame.hpp"

#include <Eigen/OrderingMethods>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "ropegrip/twin/small_angles.hpp"

namespace ropegrip::twin {
namespace {

constexpr double kTwoPi = 6.28318530717958647692;

constexpr double kPi = 3.14159265358979323846;

// To [−π, π]; the common case (already there) without a division.
inline double wrap_angle(double x) {
  return std::abs(x) <= kPi ? x : std::remainder(x, kTwoPi);
}

// Everything the element computes, for the force, the tangent and the state.
struct ElementKinematics {
  double l = 0.0;
  double inv_l = 0.0;
  double c = 1.0;  // current chord direction
  double s = 0.0;
  double ul = 0.0;
  double theta_a = 0.0;
  double theta_b = 0.0;
  double ea_l0 = 0.0;  // EA/l0
  double ei_l0 = 0.0;  // EI/l0
  double l0 = 0.0;
  double n = 0.0;
  double ma = 0.0;
  double mb = 0.0;
  double ga = 0.0;  // ∂ε̄/∂θ̄_a · l0 = (4θ̄_a − θ̄_b)/30
  double gb = 0.0;  // ∂ε̄/∂θ̄_b · l0 = (4θ̄_b − θ̄_a)/30
};

ElementKinematics element_kinematics(const CorotationalReference& ref, const model::Vector6d& q) {
  ElementKinematics k;
  const Eigen::Vector2d du(q(3) - q(0), q(4) - q(1));
  const Eigen::Vector2d d = ref.chord_mm + du;
  k.l = d.norm();
  k.inv_l = 1.0 / k.l;
  k.c = d.x() * k.inv_l;
  k.s = d.y() * k.inv_l;
  // l − l0 without cancellation: (l² − l0²)/(l + l0) = (2 d0·du + du·du)/(l + l0).
  k.ul = (2.0 * ref.chord_mm.dot(du) + du.squaredNorm()) / (k.l + ref.length_mm);
  // β0 − β from the two chord directions, in (−π, π]; then the node rotations
  // relative to the chord, wrapped to [−π, π] so that rotations of any size
  // (chord or node past ±π, several turns) give the same local state.
  // From the dot and cross products with the rest chord d0, of length
  // l0·l: no normalising on the path. The cross product is du × d0 (= d ×
  // d0, as d0 × d0 = 0): exactly 0 at rest even where the compiler fuses a
  // multiply-add.
  const Eigen::Vector2d& d0 = ref.chord_mm;
  const double beta0_minus_beta = vector_angle(
      d0.x() * d.x() + d0.y() * d.y(), d0.y() * du.x() - d0.x() * du.y(), ref.length_mm * k.l);
  k.theta_a = wrap_angle(q(2) + beta0_minus_beta);
  k.theta_b = wrap_angle(q(5) + beta0_minus_beta);
  k.ea_l0 = ref.axial_stiffness_n_per_mm;
  k.ei_l0 = ref.bending_stiffness_nmm;
  // Shallow-arch local beam (Crisfield 1991, §7.2): the mean axial strain
  // carries the bending of the element, ε̄ = u_l/l0 + (2θ̄_a² − θ̄_aθ̄_b +
  // 2θ̄_b²)/30, so an axial force stiffens or softens bending inside the
  // element, not only between elements (docs/twin.md, "Element").
  k.l0 = ref.length_mm;
  // × 1/30, not ÷ 30: three divisions fewer on a latency-bound path.
  constexpr double kThirtieth = 1.0 / 30.0;
  k.ga = (4.0 * k.theta_a - k.theta_b) * kThirtieth;
  k.gb = (4.0 * k.theta_b - k.theta_a) * kThirtieth;
  const double stretch =
      k.ul +
      k.l0 * (2.0 * k.theta_a * k.theta_a - k.theta_a * k.theta_b + 2.0 * k.theta_b * k.theta_b) *
          kThirtieth;
  k.n = k.ea_l0 * stretch;
  k.ma = k.ei_l0 * (4.0 * k.theta_a + 2.0 * k.theta_b) + k.n * k.l0 * k.ga;
  k.mb = k.ei_l0 * (2.0 * k.theta_a + 4.0 * k.theta_b) + k.n * k.l0 * k.gb;
  return k;
}

void element_force_and_tangent(const ElementKinematics& k, model::Vector6d& f,
                               model::Matrix6d* tangent) {
  model::Vector6d r, z;
  r << -k.c, -k.s, 0.0, k.c, k.s, 0.0;  // δl = rᵀ δq
  z << k.s, -k.c, 0.0, -k.s, k.c, 0.0;  // δβ = zᵀ δq / l
  const double inv_l = k.inv_l;
  // B rows: δu_l = rᵀδq, δθ̄_a = (e3 − z/l)ᵀδq, δθ̄_b = (e6 − z/l)ᵀδq; f = Bᵀ (N, M_a, M_b).
  f = k.n * r - ((k.ma + k.mb) * inv_l) * z;
  f(2) += k.ma;
  f(5) += k.mb;
  if (tangent == nullptr) return;
  // K_t = Bᵀ D B + N/l·zzᵀ + (M_a + M_b)/l²·(rzᵀ + zrᵀ), D = ∂(N, M_a, M_b)/∂(u_l, θ̄_a, θ̄_b)
  // of the shallow-arch beam. With b_a = e3 − z/l, b_b = e6 − z/l it expands to
  //   A rrᵀ + B(rzᵀ + zrᵀ) + C zzᵀ + d_na(r e3ᵀ + e3 rᵀ) + d_nb(r e6ᵀ + e6 rᵀ)
  //   + P(z e3ᵀ + e3 zᵀ) + Q(z e6ᵀ + e6 zᵀ) + d_aa e3e3ᵀ + d_bb e6e6ᵀ + d_ab(e3e6ᵀ + e6e3ᵀ),
  // and r, z are ±(c, s), ±(−s, c) on the two nodes' translations: the
  // translational blocks are ±M with M a 2×2 in (c, s), (−s, c).
  const double ea = k.ea_l0;
  const double nl = k.n * k.l0;
  const double eal = ea * k.l0 * k.l0;  // EA·l0
  const double d_nu = ea;
  const double d_na = ea * k.l0 * k.ga;
  const double d_nb = ea * k.l0 * k.gb;
  const double d_aa = 4.0 * k.ei_l0 + nl * 4.0 / 30.0 + eal * k.ga * k.ga;
  const double d_bb = 4.0 * k.ei_l0 + nl * 4.0 / 30.0 + eal * k.gb * k.gb;
  const double d_ab = 2.0 * k.ei_l0 - nl / 30.0 + eal * k.ga * k.gb;
  const double coef_a = d_nu;
  const double coef_b = (k.ma + k.mb) * inv_l * inv_l - (d_na + d_nb) * inv_l;
  const double coef_c = k.n * inv_l + (d_aa + d_bb + 2.0 * d_ab) * inv_l * inv_l;
  const double coef_p = -(d_aa + d_ab) * inv_l;
  const double coef_q = -(d_bb + d_ab) * inv_l;
  const double c = k.c, s = k.s;
  const double m00 = coef_a * c * c - 2.0 * coef_b * c * s + coef_c * s * s;
  const double m01 = (coef_a - coef_c) * c * s + coef_b * (c * c - s * s);
  const double m11 = coef_a * s * s + 2.0 * coef_b * c * s + coef_c * c * c;
  // Node b's translations against θ_a, θ_b: d_n·(c, s) + P or Q·(−s, c); node a's the negatives.
  const double t3x = d_na * c - coef_p * s, t3y = d_na * s + coef_p * c;
  const double t6x = d_nb * c - coef_q * s, t6y = d_nb * s + coef_q * c;
  model::Matrix6d& kt = *tangent;
  kt << m00, m01, -t3x, -m00, -m01, -t6x,  //
      m01, m11, -t3y, -m01, -m11, -t6y,    //
      -t3x, -t3y, d_aa, t3x, t3y, d_ab,    //
      -m00, -m01, t3x, m00, m01, t6x,      //
      -m01, -m11, t3y, m01, m11, t6y,      //
      -t6x, -t6y, d_ab, t6x, t6y, d_bb;
}

std::string at_element(size_t i) {
  return "element " + std::to_string(i);
}

}  // namespace

// ---------------------------------------------------------------------------
// Element

CorotationalReference corotational_reference(const model::MeshElement& e,
                                             const Eigen::Vector2d& xa0, const Eigen::Vector2d& xb0,
                                             double youngs_modulus_mpa) {
  CorotationalReference ref;
  ref.chord_mm = xb0 - xa0;
  ref.length_mm = ref.chord_mm.norm();
  ref.axial_stiffness_n_per_mm = youngs_modulus_mpa * e.area_mm2 / ref.length_mm;
  ref.bending_stiffness_nmm = youngs_modulus_mpa * e.second_moment_mm4 / ref.length_mm;
  return ref;
}

void corotational_element(const CorotationalReference& reference, const model::Vector6d& q_e,
                          model::Vector6d& internal_force, model::Matrix6d* tangent) {
  element_force_and_tangent(element_kinematics(reference, q_e), internal_force, tangent);
}

void corotational_element(const model::MeshElement& e, const Eigen::Vector2d& xa0,
                          const Eigen::Vector2d& xb0, const model::Vector6d& q_e,
                          double youngs_modulus_mpa, model::Vector6d& internal_force,
                          model::Matrix6d* tangent) {
  corotational_element(corotational_reference(e, xa0, xb0, youngs_modulus_mpa), q_e, internal_force,
                       tangent);
}

CorotationalLocalState corotational_local_state(const model::MeshElement& e,
                                                const Eigen::Vector2d& xa0,
                                                const Eigen::Vector2d& xb0,
                                                const model::Vector6d& q_e,
                                                double youngs_modulus_mpa) {
  const ElementKinematics k =
      element_kinematics(corotational_reference(e, xa0, xb0, youngs_modulus_mpa), q_e);
  CorotationalLocalState out;
  out.length_mm = k.l;
  out.chord_angle_rad = std::atan2(k.s, k.c);
  out.stretch_mm = k.ul;
  out.theta_a_rad = k.theta_a;
  out.theta_b_rad = k.theta_b;
  out.axial_force_n = k.n;
  out.moment_a_nmm = k.ma;
  out.moment_b_nmm = k.mb;
  return out;
}

// ---------------------------------------------------------------------------
// Sparse LDLᵀ

namespace {

// Elimination tree, column counts and row patterns of L for the upper
// pattern (ap, ai) of an n×n matrix.
SparseLdlt::Symbolic symbolic_factorization(int n_cols, const int* ap, const int* ai) {
  SparseLdlt::Symbolic out;
  const size_t n = static_cast<size_t>(n_cols);
  std::vector<int> parent(n, -1), flag(n, -1), count(n, 0), stack(n, 0);
  // Row k of L is the set of nodes reached in the tree from the entries of
  // column k of the upper triangle.
  for (int k = 0; k < n_cols; ++k) {
    flag[static_cast<size_t>(k)] = k;
    for (int p = ap[k]; p < ap[k + 1]; ++p) {
      for (int i = ai[p]; i < k && flag[static_cast<size_t>(i)] != k;
           i = parent[static_cast<size_t>(i)]) {
        if (parent[static_cast<size_t>(i)] == -1) parent[static_cast<size_t>(i)] = k;
        ++count[static_cast<size_t>(i)];
        flag[static_cast<size_t>(i)] = k;
      }
    }
  }
  out.lp.assign(n + 1, 0);
  for (size_t k = 0; k < n; ++k) out.lp[k + 1] = out.lp[k] + count[k];
  const size_t nnz = static_cast<size_t>(out.lp[n]);
  out.li.assign(nnz, 0);
  // Every row pattern in topological order, and where each L(k, i) is stored:
  // the numeric phase then walks fixed index lists only.
  out.row_start.assign(n + 1, 0);
  out.row_column.assign(nnz, 0);
  out.row_position.assign(nnz, 0);
  std::fill(flag.begin(), flag.end(), -1);
  std::vector<int> filled(n, 0);
  size_t t = 0;
  for (int k = 0; k < n_cols; ++k) {
    int top = n_cols;
    flag[static_cast<size_t>(k)] = k;
    for (int p = ap[k]; p < ap[k + 1]; ++p) {
      int len = 0;
      for (int i = ai[p]; i < k && flag[static_cast<size_t>(i)] != k;
           i = parent[static_cast<size_t>(i)]) {
        stack[static_cast<size_t>(len++)] = i;
        flag[static_cast<size_t>(i)] = k;
      }
      // Reversed onto the top of `pattern` (kept in the tail of `stack`).
      while (len > 0) {
        const int i = stack[static_cast<size_t>(--len)];
        stack[static_cast<size_t>(--top)] = i;
      }
    }
    for (; top < n_cols; ++top) {
      const int i = stack[static_cast<size_t>(top)];
      const int position = out.lp[static_cast<size_t>(i)] + filled[static_cast<size_t>(i)]++;
      out.li[static_cast<size_t>(position)] = k;
      out.row_column[t] = i;
      out.row_position[t] = position;
      ++t;
    }
    out.row_start[static_cast<size_t>(k) + 1] = static_cast<int>(t);
  }
  return out;
}

// 3×3 column-major kernels of the block LDLᵀ, written out: Eigen's fixed
// 3×3 products (Map<Matrix3d>) on SSE2 packets spilled to the stack (perf
// annotate); written out, the node-14 grasp took 40.3 ms against 43.2 ms
// (docs/twin.md "Cost").
// out −= a b
inline void subtract_product(double* out, const double* a, const double* b) {
  for (int c = 0; c < 3; ++c) {
    const double b0 = b[3 * c], b1 = b[3 * c + 1], b2 = b[3 * c + 2];
    out[3 * c] -= a[0] * b0 + a[3] * b1 + a[6] * b2;
    out[3 * c + 1] -= a[1] * b0 + a[4] * b1 + a[7] * b2;
    out[3 * c + 2] -= a[2] * b0 + a[5] * b1 + a[8] * b2;
  }
}

// The LDLᵀ of a symmetric 3×3 block (its lower triangle): the pivots d,
// and its inverse L⁻ᵀ diag(1/d) L⁻¹ into inv (column-major). Three
// divisions in a row, for the blocks whose adjugate would lose digits.
inline void ldlt_block_inverse(double m00, double m10, double m20, double m11, double m21,
                               double m22, double* pivots, double* inv) {
  const double l10 = m10 / m00, l20 = m20 / m00;
  const double d1 = m11 - l10 * l10 * m00;
  const double l21 = (m21 - l20 * l10 * m00) / d1;
  const double d2 = m22 - l20 * l20 * m00 - l21 * l21 * d1;
  pivots[0] = m00;
  pivots[1] = d1;
  pivots[2] = d2;
  // L⁻¹ has rows (1, 0, 0), (a, 1, 0), (b, c, 1).
  const double a = -l10, b = l10 * l21 - l20, c = -l21;
  const double i0 = 1.0 / m00, i1 = 1.0 / d1, i2 = 1.0 / d2;
  inv[0] = i0 + a * a * i1 + b * b * i2;
  inv[1] = inv[3] = a * i1 + b * c * i2;
  inv[2] = inv[6] = b * i2;
  inv[4] = i1 + c * c * i2;
  inv[5] = inv[7] = c * i2;
  inv[8] = i2;
}

// out = aᵀ b
inline void transposed_product(double* out, const double* a, const double* b) {
  for (int c = 0; c < 3; ++c) {
    const double b0 = b[3 * c], b1 = b[3 * c + 1], b2 = b[3 * c + 2];
    for (int r = 0; r < 3; ++r)
      out[r + 3 * c] = a[3 * r] * b0 + a[3 * r + 1] * b1 + a[3 * r + 2] * b2;
  }
}

}  // namespace

void SparseLdlt::analyze(const Eigen::SparseMatrix<double>& a) {
  if (a.rows() != a.cols() || !a.isCompressed()) {
    throw std::invalid_argument("SparseLdlt: the matrix must be square and compressed");
  }
  n_ = static_cast<int>(a.cols());
  factorized_ = false;
  const int* ap = a.outerIndexPtr();
  const int* ai = a.innerIndexPtr();
  // Whole 3×3 blocks? Then the block pattern, and where each block's entries are.
  blocked_ = n_ > 0 && n_ % 3 == 0;
  const int nb = n_ / 3;
  std::vector<int> bap(1, 0), bai;
  for (int kb = 0; blocked_ && kb < nb; ++kb) {
    // Block rows of block column kb from its first scalar column; the other
    // two must list the same blocks, complete.
    const int k0 = 3 * kb;
    for (int c = 0; c < 3 && blocked_; ++c) {
      const int k = k0 + c;
      std::vector<int> rows;
      for (int p = ap[k]; p < ap[k + 1]; ++p) {
        if (ai[p] <= k) rows.push_back(ai[p]);
      }
      // Expected: for each block row I < kb, 3I..3I+2; for I = kb, 3kb..k.
      size_t r = 0;
      std::vector<int> blocks;
      while (r < rows.size()) {
        const int ib = rows[r] / 3;
        const int last = ib < kb ? 3 * ib + 2 : k;
        for (int i = 3 * ib; i <= last; ++i, ++r) {
          if (r >= rows.size() || rows[r] != i) {
            blocked_ = false;
            break;
          }
        }
        if (!blocked_) break;
        blocks.push_back(ib);
      }
      if (!blocked_) break;
      if (blocks.empty() || blocks.back() != kb) blocked_ = false;
      if (c == 0) {
        bai.insert(bai.end(), blocks.begin(), blocks.end());
      } else if (!std::equal(blocks.begin(), blocks.end(), bai.begin() + bap.back())) {
        blocked_ = false;
      }
    }
    bap.push_back(static_cast<int>(bai.size()));
  }
  if (blocked_) {
    sym_ = symbolic_factorization(nb, bap.data(), bai.data());
    a_start_ = bap;
    a_row_ = bai;
    a_pos_.assign(9 * bai.size(), -1);
    const auto position = [&](int row, int col) {
      const int* b = ai + ap[col];
      const int* e = ai + ap[col + 1];
      const int* it = std::lower_bound(b, e, row);
      if (it == e || *it != row) throw std::logic_error("SparseLdlt: block pattern");
      return static_cast<int>(it - ai);
    };
    for (int kb = 0; kb < nb; ++kb) {
      for (int t = bap[static_cast<size_t>(kb)]; t < bap[static_cast<size_t>(kb) + 1]; ++t) {
        const int ib = bai[static_cast<size_t>(t)];
        for (int c = 0; c < 3; ++c) {
          for (int r = 0; r < 3; ++r) {
            const int row = 3 * ib + r, col = 3 * kb + c;
            a_pos_[static_cast<size_t>(9 * t + 3 * c + r)] =
                row <= col ? position(row, col) : position(col, row);
          }
        }
      }
    }
    lx_.assign(9 * sym_.li.size(), 0.0);
    d_.assign(9 * static_cast<size_t>(nb), 0.0);
    y_.assign(9 * static_cast<size_t>(nb), 0.0);
    return;
  }
  sym_ = symbolic_factorization(n_, ap, ai);
  lx_.assign(sym_.li.size(), 0.0);
  d_.assign(static_cast<size_t>(n_), 0.0);
  y_.assign(static_cast<size_t>(n_), 0.0);
}

Eigen::Index SparseLdlt::factor_nonzeros() const {
  // A block column's unit-lower 3×3 pivot factor has 3 entries below its diagonal.
  return blocked_ ? static_cast<Eigen::Index>(9 * sym_.li.size() + n_)
                  : static_cast<Eigen::Index>(sym_.li.size());
}

bool SparseLdlt::factorize(const Eigen::SparseMatrix<double>& a) {
  factorized_ = false;
  failed_column_ = -1;
  negative_pivots_ = 0;
  if (a.cols() != n_ || a.rows() != n_) {
    throw std::logic_error("SparseLdlt::factorize: the matrix is not the analysed size");
  }
  if (blocked_) return factorize_blocked(a);
  const int* ap = a.outerIndexPtr();
  const int* ai = a.innerIndexPtr();
  const double* ax = a.valuePtr();
  const int* lp = sym_.lp.data();
  const int* li = sym_.li.data();
  const int* row_start = sym_.row_start.data();
  const int* row_column = sym_.row_column.data();
  const int* row_position = sym_.row_position.data();
  double* lx = lx_.data();
  double* y = y_.data();
  double* d = d_.data();
  for (int k = 0; k < n_; ++k) {
    // A(0:k, k) into y, then row k of L by a sparse triangular solve.
    for (int p = ap[k]; p < ap[k + 1]; ++p) {
      if (ai[p] <= k) y[ai[p]] += ax[p];
    }
    const double akk = y[k];
    double dk = akk;
    y[k] = 0.0;
    for (int t = row_start[k]; t < row_start[k + 1]; ++t) {
      const int i = row_column[t];
      const int position = row_position[t];
      const double yi = y[i];
      y[i] = 0.0;
      for (int p = lp[i]; p < position; ++p) y[li[p]] -= lx[p] * yi;
      const double lki = yi / d[i];
      dk -= lki * yi;
      lx[position] = lki;
    }
    d[k] = dk;
    if (!std::isfinite(dk) || std::abs(dk) <= 1e-13 * std::abs(akk)) {
      failed_column_ = k;
      return false;  // y is clean: every entry touched was in row k's pattern
    }
    if (dk < 0.0) ++negative_pivots_;
  }
  factorized_ = true;
  return true;
}

// Block column K: Y = A(0:K, K) (3×3 blocks), the block triangular solve
// L(0:K, 0:K) Y = A(0:K, K) over row K's pattern gives Y_I = D_I L(K, I)ᵀ,
// so L(K, I) = Y_Iᵀ D_I⁻¹ and D_K = A_KK − Σ L(K, I) Y_I, kept as D_K⁻¹;
// the pivots of D_K's own LDLᵀ are those of the scalar LDLᵀ.
bool SparseLdlt::factorize_blocked(const Eigen::SparseMatrix<double>& a) {
  const double* ax = a.valuePtr();
  const int* lp = sym_.lp.data();
  const int* li = sym_.li.data();
  const int* row_start = sym_.row_start.data();
  const int* row_column = sym_.row_column.data();
  const int* row_position = sym_.row_position.data();
  double* lx = lx_.data();
  double* y = y_.data();
  double* dinv = d_.data();
  const int nb = n_ / 3;
  for (int k = 0; k < nb; ++k) {
    for (int t = a_start_[static_cast<size_t>(k)]; t < a_start_[static_cast<size_t>(k) + 1]; ++t) {
      double* yb = y + 9 * a_row_[static_cast<size_t>(t)];
      const int* pos = &a_pos_[static_cast<size_t>(9 * t)];
      for (int e = 0; e < 9; ++e) yb[e] += ax[pos[e]];
    }
    // D_K's lower triangle (column-major 3×3: entry (r, c) at r + 3c), and
    // A_KK's diagonal for the pivot test.
    double* ykk = y + 9 * k;
    double m00 = ykk[0], m10 = ykk[1], m20 = ykk[2], m11 = ykk[4], m21 = ykk[5], m22 = ykk[8];
    const double akk[3] = {m00, m11, m22};
    std::fill(ykk, ykk + 9, 0.0);
    for (int t = row_start[k]; t < row_start[k + 1]; ++t) {
      const int i = row_column[t];
      const int position = row_position[t];
      double* yb = y + 9 * i;
      double yi[9];
      std::copy(yb, yb + 9, yi);
      std::fill(yb, yb + 9, 0.0);
      for (int p = lp[i]; p < position; ++p) subtract_product(y + 9 * li[p], lx + 9 * p, yi);
      // L(K, I) = Y_Iᵀ D_I⁻¹, then D_K −= L(K, I) Y_I (symmetric: its lower triangle).
      double* lki = lx + 9 * position;
      transposed_product(lki, yi, dinv + 9 * i);
      m00 -= lki[0] * yi[0] + lki[3] * yi[1] + lki[6] * yi[2];
      m10 -= lki[1] * yi[0] + lki[4] * yi[1] + lki[7] * yi[2];
      m20 -= lki[2] * yi[0] + lki[5] * yi[1] + lki[8] * yi[2];
      m11 -= lki[1] * yi[3] + lki[4] * yi[4] + lki[7] * yi[5];
      m21 -= lki[2] * yi[3] + lki[5] * yi[4] + lki[8] * yi[5];
      m22 -= lki[2] * yi[6] + lki[5] * yi[7] + lki[8] * yi[8];
    }
    // D_K⁻¹ by its adjugate from the lower triangle: one division on the
    // path to the next block column (the LDLᵀ of D_K took three in a row
    // there, about half a column's latency). The pivots of D_K's own LDLᵀ,
    // for the singularity test and the inertia, are its leading minors'
    // ratios: d0 = m00, d1 = (m00 m11 − m10²)/m00, d2 = det/(m00 m11 − m10²).
    // Where the determinant or the 2×2 minor cancels by more than six
    // digits (an ill-conditioned or near-singular block: the adjugate's
    // error grows as ε·λ₁²/λ₂, the LDLᵀ's as ε·λ₁/λ₃), the LDLᵀ itself.
    double* dk_inv = dinv + 9 * k;  // symmetric: column-major and row-major alike
    const double cof00 = m11 * m22 - m21 * m21, cof10 = m20 * m21 - m10 * m22;
    const double cof20 = m10 * m21 - m20 * m11, cof11 = m00 * m22 - m20 * m20;
    const double cof21 = m10 * m20 - m00 * m21, cof22 = m00 * m11 - m10 * m10;
    const double det = m00 * cof00 + m10 * cof10 + m20 * cof20;
    const double det_terms = std::abs(m00 * cof00) + std::abs(m10 * cof10) + std::abs(m20 * cof20);
    const double minor_terms = std::abs(m00 * m11) + m10 * m10;
    double pivots[3];
    const bool adjugate = std::abs(det) > 1e-6 * det_terms && std::abs(cof22) > 1e-6 * minor_terms;
    if (adjugate) {
      pivots[0] = m00;
      pivots[1] = cof22 / m00;
      pivots[2] = det / cof22;
    } else {
      ldlt_block_inverse(m00, m10, m20, m11, m21, m22, pivots, dk_inv);
    }
    for (int j = 0; j < 3; ++j) {
      if (!std::isfinite(pivots[j]) || std::abs(pivots[j]) <= 1e-13 * std::abs(akk[j])) {
        failed_column_ = 3 * k + j;
        // Clean the scratch of the blocks gathered but not yet eliminated.
        std::fill(y_.begin(), y_.end(), 0.0);
        return false;
      }
      if (pivots[j] < 0.0) ++negative_pivots_;
    }
    if (adjugate) {
      const double inv_det = 1.0 / det;
      dk_inv[0] = cof00 * inv_det;
      dk_inv[1] = dk_inv[3] = cof10 * inv_det;
      dk_inv[2] = dk_inv[6] = cof20 * inv_det;
      dk_inv[4] = cof11 * inv_det;
      dk_inv[5] = dk_inv[7] = cof21 * inv_det;
      dk_inv[8] = cof22 * inv_det;
    }
  }
  factorized_ = true;
  return true;
}

void SparseLdlt::solve_in_place(Eigen::Ref<Eigen::VectorXd> b) const {
  if (!factorized_ || b.size() != n_) {
    throw std::logic_error("SparseLdlt::solve_in_place: no valid factorisation of this size");
  }
  const int* lp = sym_.lp.data();
  const int* li = sym_.li.data();
  const double* lx = lx_.data();
  double* x = b.data();
  if (blocked_) {
    // Written out like the factorisation's kernels (column-major 3×3 blocks).
    const int nb = n_ / 3;
    const double* dinv = d_.data();
    for (int j = 0; j < nb; ++j) {  // L y = b
      const double b0 = x[3 * j], b1 = x[3 * j + 1], b2 = x[3 * j + 2];
      for (int p = lp[j]; p < lp[j + 1]; ++p) {
        const double* l = lx + 9 * p;
        double* xi = x + 3 * li[p];
        xi[0] -= l[0] * b0 + l[3] * b1 + l[6] * b2;
        xi[1] -= l[1] * b0 + l[4] * b1 + l[7] * b2;
        xi[2] -= l[2] * b0 + l[5] * b1 + l[8] * b2;
      }
    }
    for (int j = 0; j < nb; ++j) {
      const double* m = dinv + 9 * j;
      const double b0 = x[3 * j], b1 = x[3 * j + 1], b2 = x[3 * j + 2];
      x[3 * j] = m[0] * b0 + m[3] * b1 + m[6] * b2;
      x[3 * j + 1] = m[1] * b0 + m[4] * b1 + m[7] * b2;
      x[3 * j + 2] = m[2] * b0 + m[5] * b1 + m[8] * b2;
    }
    for (int j = nb - 1; j >= 0; --j) {  // Lᵀ x = y
      double b0 = x[3 * j], b1 = x[3 * j + 1], b2 = x[3 * j + 2];
      for (int p = lp[j]; p < lp[j + 1]; ++p) {
        const double* l = lx + 9 * p;
        const double* xi = x + 3 * li[p];
        b0 -= l[0] * xi[0] + l[1] * xi[1] + l[2] * xi[2];
        b1 -= l[3] * xi[0] + l[4] * xi[1] + l[5] * xi[2];
        b2 -= l[6] * xi[0] + l[7] * xi[1] + l[8] * xi[2];
      }
      x[3 * j] = b0;
      x[3 * j + 1] = b1;
      x[3 * j + 2] = b2;
    }
    return;
  }
  for (int j = 0; j < n_; ++j) {  // L y = b
    const double bj = x[j];
    for (int p = lp[j]; p < lp[j + 1]; ++p) x[li[p]] -= lx[p] * bj;
  }
  for (int j = 0; j < n_; ++j) x[j] /= d_[static_cast<size_t>(j)];
  for (int j = n_ - 1; j >= 0; --j) {  // Lᵀ x = y
    double bj = x[j];
    for (int p = lp[j]; p < lp[j + 1]; ++p) bj -= lx[p] * x[li[p]];
    x[j] = bj;
  }
}

// ---------------------------------------------------------------------------
// Model

int NonlinearFrameModel::coupling(int node_i, int node_j) const {
  if (node_i < 0 || node_i >= node_count || node_j < 0 || node_j >= node_count) return -1;
  const auto begin = coupling_node.begin() + coupling_start[static_cast<size_t>(node_i)];
  const auto end = coupling_node.begin() + coupling_start[static_cast<size_t>(node_i) + 1];
  const auto it = std::lower_bound(begin, end, node_j);
  if (it == end || *it != node_j) return -1;
  return static_cast<int>(it - coupling_node.begin());
}

NonlinearFrameModel build_nonlinear_frame_model(
    const model::FingerMesh& mesh, double youngs_modulus_mpa,
    const std::vector<std::pair<int, int>>& extra_node_couplings) {
  if (!(youngs_modulus_mpa > 0.0) || !std::isfinite(youngs_modulus_mpa)) {
    throw std::invalid_argument("nonlinear frame: Young's modulus must be positive and finite");
  }
  NonlinearFrameModel m;
  m.youngs_modulus_mpa = youngs_modulus_mpa;
  m.node_count = static_cast<int>(mesh.nodes_mm.size());
  m.dof_count = 3 * m.node_count;
  m.nodes_mm = mesh.nodes_mm;
  m.elements = mesh.elements;
  m.clamped_nodes = mesh.clamped_nodes;
  const auto valid_node = [&m](int n) { return n >= 0 && n < m.node_count; };

  std::vector<int> element_count(static_cast<size_t>(m.node_count), 0);
  for (size_t i = 0; i < m.elements.size(); ++i) {
    const model::MeshElement& e = m.elements[i];
    if (!valid_node(e.node_a) || !valid_node(e.node_b) || e.node_a == e.node_b) {
      throw std::invalid_argument("nonlinear frame: " + at_element(i) + " has invalid nodes");
    }
    const double l0 =
        (m.nodes_mm[static_cast<size_t>(e.node_b)] - m.nodes_mm[static_cast<size_t>(e.node_a)])
            .norm();
    if (!(l0 > 0.0) || std::abs(l0 - e.length_mm) > 1e-9 * l0) {
      std::ostringstream msg;
      msg << "nonlinear frame: " << at_element(i) << " is " << l0
          << " mm between its nodes but its length_mm is " << e.length_mm;
      throw std::invalid_argument(msg.str());
    }
    if (!(e.area_mm2 > 0.0) || !(e.second_moment_mm4 > 0.0)) {
      throw std::invalid_argument("nonlinear frame: " + at_element(i) +
                                  " needs a positive area and second moment");
    }
    ++element_count[static_cast<size_t>(e.node_a)];
    ++element_count[static_cast<size_t>(e.node_b)];
  }
  for (int n = 0; n < m.node_count; ++n) {
    if (element_count[static_cast<size_t>(n)] == 0) {
      throw std::invalid_argument("nonlinear frame: node " + std::to_string(n) +
                                  " belongs to no element");
    }
  }
  if (m.clamped_nodes.empty()) {
    throw std::invalid_argument("nonlinear frame: the mesh has no clamped node");
  }

  // DOF maps: clamps, then free DOFs in global order (renumbered below).
  m.free_index.assign(static_cast<size_t>(m.dof_count), 0);
  for (int node : m.clamped_nodes) {
    if (!valid_node(node)) throw std::invalid_argument("nonlinear frame: invalid clamped node");
    for (int c = 0; c < 3; ++c) {
      if (m.free_index[static_cast<size_t>(3 * node + c)] < 0) continue;  // listed twice
      m.free_index[static_cast<size_t>(3 * node + c)] = -1;
      m.clamped_dofs.push_back(3 * node + c);
    }
  }
  int next = 0;
  for (int& f : m.free_index) {
    if (f >= 0) f = next++;
  }
  m.free_dof_count = next;

  // Node couplings.
  std::vector<std::vector<int>> neighbours(static_cast<size_t>(m.node_count));
  const auto couple = [&](int i, int j) {
    neighbours[static_cast<size_t>(i)].push_back(j);
    neighbours[static_cast<size_t>(j)].push_back(i);
  };
  for (int n = 0; n < m.node_count; ++n) neighbours[static_cast<size_t>(n)].push_back(n);
  for (const model::MeshElement& e : m.elements) couple(e.node_a, e.node_b);
  for (const auto& [i, j] : extra_node_couplings) {
    if (!valid_node(i) || !valid_node(j)) {
      throw std::invalid_argument("nonlinear frame: extra coupling (" + std::to_string(i) + ", " +
                                  std::to_string(j) + ") names a node that does not exist");
    }
    couple(i, j);
  }
  m.coupling_start.assign(static_cast<size_t>(m.node_count) + 1, 0);
  for (int n = 0; n < m.node_count; ++n) {
    std::vector<int>& list = neighbours[static_cast<size_t>(n)];
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    m.coupling_node.insert(m.coupling_node.end(), list.begin(), list.end());
    m.coupling_start[static_cast<size_t>(n) + 1] = static_cast<int>(m.coupling_node.size());
  }

  // Fill-reducing order of the free nodes (AMD on the node graph). A node's
  // three DOFs stay together, so the factorisation works on 3×3 blocks. The
  // clamps take whole nodes, so free DOF f (global order) is component f % 3
  // of free node f / 3.
  const int nf = m.free_dof_count;
  const int free_nodes = nf / 3;
  std::vector<int> free_node_of(static_cast<size_t>(m.node_count), -1);
  for (int n = 0; n < m.node_count; ++n) {
    const int f = m.free_index[static_cast<size_t>(3 * n)];
    if (f >= 0) free_node_of[static_cast<size_t>(n)] = f / 3;
  }
  std::vector<Eigen::Triplet<double, int>> entries;
  for (int i = 0; i < m.node_count; ++i) {
    for (int c = m.coupling_start[static_cast<size_t>(i)];
         c < m.coupling_start[static_cast<size_t>(i) + 1]; ++c) {
      const int j = m.coupling_node[static_cast<size_t>(c)];
      const int fi = free_node_of[static_cast<size_t>(i)];
      const int fj = free_node_of[static_cast<size_t>(j)];
      if (fi >= 0 && fj >= 0) entries.emplace_back(fi, fj, 1.0);
    }
  }
  Eigen::SparseMatrix<double, Eigen::ColMajor, int> full(free_nodes, free_nodes);
  full.setFromTriplets(entries.begin(), entries.end());
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> order;
  Eigen::AMDOrdering<int> amd;
  amd(full, order);  // order.indices()(k): the (global-order) free node eliminated k-th
  std::vector<int> node_rank(static_cast<size_t>(free_nodes), -1);
  if (order.size() == free_nodes) {
    for (int k = 0; k < free_nodes; ++k) node_rank[static_cast<size_t>(order.indices()(k))] = k;
  } else {
    for (int k = 0; k < free_nodes; ++k) node_rank[static_cast<size_t>(k)] = k;
  }
  std::vector<int> renumber(static_cast<size_t>(nf), -1);
  for (int f = 0; f < nf; ++f) {
    renumber[static_cast<size_t>(f)] = 3 * node_rank[static_cast<size_t>(f / 3)] + f % 3;
  }
  m.free_dofs.assign(static_cast<size_t>(nf), -1);
  for (int g = 0; g < m.dof_count; ++g) {
    int& f = m.free_index[static_cast<size_t>(g)];
    if (f < 0) continue;
    f = renumber[static_cast<size_t>(f)];
    m.free_dofs[static_cast<size_t>(f)] = g;
  }

  // Upper triangle in the new numbering.
  entries.clear();
  for (int i = 0; i < m.node_count; ++i) {
    for (int c = m.coupling_start[static_cast<size_t>(i)];
         c < m.coupling_start[static_cast<size_t>(i) + 1]; ++c) {
      const int j = m.coupling_node[static_cast<size_t>(c)];
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          const int fi = m.free_index[static_cast<size_t>(3 * i + a)];
          const int fj = m.free_index[static_cast<size_t>(3 * j + b)];
          if (fi >= 0 && fj >= 0 && fi <= fj) entries.emplace_back(fi, fj, 0.0);
        }
      }
    }
  }
  m.tangent_pattern.resize(nf, nf);
  m.tangent_pattern.setFromTriplets(entries.begin(), entries.end());
  m.tangent_pattern.makeCompressed();
  const int* outer = m.tangent_pattern.outerIndexPtr();
  const int* inner = m.tangent_pattern.innerIndexPtr();
  const auto value_position = [&](int row, int col) {
    const int* b = inner + outer[col];
    const int* e = inner + outer[col + 1];
    const int* it = std::lower_bound(b, e, row);
    if (it == e || *it != row) throw std::logic_error("nonlinear frame: pattern construction");
    return static_cast<int>(it - inner);
  };
  m.block_value_index.assign(9 * m.coupling_node.size(), -1);
  for (int i = 0; i < m.node_count; ++i) {
    for (int c = m.coupling_start[static_cast<size_t>(i)];
         c < m.coupling_start[static_cast<size_t>(i) + 1]; ++c) {
      const int j = m.coupling_node[static_cast<size_t>(c)];
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          const int fi = m.free_index[static_cast<size_t>(3 * i + a)];
          const int fj = m.free_index[static_cast<size_t>(3 * j + b)];
          if (fi >= 0 && fj >= 0 && fi <= fj) {
            m.block_value_index[static_cast<size_t>(9 * c + 3 * a + b)] = value_position(fi, fj);
          }
        }
      }
    }
  }
  for (const model::MeshElement& e : m.elements) {
    m.element_reference.push_back(
        corotational_reference(e, m.nodes_mm[static_cast<size_t>(e.node_a)],
                               m.nodes_mm[static_cast<size_t>(e.node_b)], youngs_modulus_mpa));
  }
  m.element_blocks.reserve(m.elements.size());
  for (const model::MeshElement& e : m.elements) {
    m.element_blocks.push_back({m.coupling(e.node_a, e.node_a), m.coupling(e.node_a, e.node_b),
                                m.coupling(e.node_b, e.node_a), m.coupling(e.node_b, e.node_b)});
  }
  // Per element, the entries of its 6×6 tangent that land in the stored
  // triangle (free DOFs, row ≤ column in the elimination order): a symmetric
  // element matrix has each off-diagonal pair once there.
  m.element_scatter_start.assign(1, 0);
  for (size_t i = 0; i < m.elements.size(); ++i) {
    const std::array<int, 4>& blocks = m.element_blocks[i];
    for (int bi = 0; bi < 2; ++bi) {
      for (int bj = 0; bj < 2; ++bj) {
        const int* index =
            &m.block_value_index[static_cast<size_t>(9 * blocks[static_cast<size_t>(2 * bi + bj)])];
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) {
            const int v = index[3 * r + c];
            if (v < 0) continue;
            m.element_scatter_local.push_back(6 * (3 * bj + c) + (3 * bi + r));
            m.element_scatter_value.push_back(v);
          }
        }
      }
    }
    m.element_scatter_start.push_back(static_cast<int>(m.element_scatter_value.size()));
  }

  // The unloaded structure must be stable: K(0) positive definite on the free DOFs.
  NonlinearFrameData data(m);
  assemble_internal(m, data);
  if (!data.factor.factorize(data.tangent) || data.factor.negative_pivots() > 0) {
    const int f = data.factor.failed_column();
    std::string where;
    if (f >= 0) {
      const int g = m.free_dofs[static_cast<size_t>(f)];
      where = " (at node " + std::to_string(g / 3) + ", component " + std::to_string(g % 3) + ")";
    }
    throw std::invalid_argument(
        "nonlinear frame: the clamped stiffness at q = 0 is not positive definite" + where +
        ": is every part of the mesh connected to a clamp?");
  }
  return m;
}

// ---------------------------------------------------------------------------
// Data and assembly

NonlinearFrameData::NonlinearFrameData(const NonlinearFrameModel& model)
    : q(Eigen::VectorXd::Zero(model.dof_count)),
      internal_force(Eigen::VectorXd::Zero(model.dof_count)),
      residual(Eigen::VectorXd::Zero(model.dof_count)),
      reactions(Eigen::VectorXd::Zero(model.dof_count)),
      tangent(model.tangent_pattern),
      term_residual(Eigen::VectorXd::Zero(model.dof_count)),
      correction(Eigen::VectorXd::Zero(model.dof_count)),
      free_work(Eigen::VectorXd::Zero(model.free_dof_count)),
      q_iterate(Eigen::VectorXd::Zero(model.dof_count)),
      q_step_start(Eigen::VectorXd::Zero(model.dof_count)),
      q_previous(Eigen::VectorXd::Zero(model.dof_count)) {
  tangent.makeCompressed();
  factor.analyze(tangent);
}

void reset(NonlinearFrameData& data) {
  data.q.setZero();
}

void assemble_internal(const NonlinearFrameModel& model, NonlinearFrameData& data,
                       bool with_tangent) {
  if (data.q.size() != model.dof_count ||
      data.tangent.nonZeros() != model.tangent_pattern.nonZeros()) {
    throw std::logic_error("assemble_internal: the data was not made for this model");
  }
  data.internal_force.setZero();
  double* values = data.tangent.valuePtr();
  if (with_tangent) std::fill(values, values + data.tangent.nonZeros(), 0.0);
  double max_rotation = 0.0;
  model::Vector6d qe, fe;
  model::Matrix6d ke;
  const int* scatter_start = model.element_scatter_start.data();
  const int* scatter_local = model.element_scatter_local.data();
  const int* scatter_value = model.element_scatter_value.data();
  for (size_t i = 0; i < model.elements.size(); ++i) {
    const model::MeshElement& e = model.elements[i];
    const int a3 = 3 * e.node_a;
    const int b3 = 3 * e.node_b;
    qe << data.q.segment<3>(a3), data.q.segment<3>(b3);
    const ElementKinematics k = element_kinematics(model.element_reference[i], qe);
    max_rotation = std::max({max_rotation, std::abs(k.theta_a), std::abs(k.theta_b)});
    element_force_and_tangent(k, fe, with_tangent ? &ke : nullptr);
    data.internal_force.segment<3>(a3) += fe.head<3>();
    data.internal_force.segment<3>(b3) += fe.tail<3>();
    if (!with_tangent) continue;
    // The element's entries in the stored (upper, free) triangle, listed once.
    const double* kv = ke.data();  // column-major: entry (r, c) at 6c + r
    for (int t = scatter_start[i]; t < scatter_start[i + 1]; ++t) {
      values[scatter_value[t]] += kv[scatter_local[t]];
    }
  }
  data.max_local_rotation_rad = max_rotation;
}

// ---------------------------------------------------------------------------
// Tangent accumulator

TangentAccumulator::TangentAccumulator(const NonlinearFrameModel& model) : model_(&model) {}

TangentAccumulator::TangentAccumulator(const NonlinearFrameModel& model,
                                       Eigen::SparseMatrix<double>& tangent)
    : model_(&model), values_(tangent.valuePtr()) {
  if (tangent.nonZeros() != model.tangent_pattern.nonZeros()) {
    throw std::logic_error("TangentAccumulator: the tangent does not have the model's pattern");
  }
}

namespace {

[[noreturn]] void not_coupled(int node_i, int node_j) {
  throw std::logic_error("TangentAccumulator: nodes " + std::to_string(node_i) + " and " +
                         std::to_string(node_j) +
                         " are not coupled in the tangent pattern (declare the pair in "
                         "build_nonlinear_frame_model's extra_node_couplings)");
}

}  // namespace

void TangentAccumulator::add_block(int node_i, int node_j, const Eigen::Matrix3d& block) {
  if (values_ == nullptr) return;  // a residual-only evaluation
  const int c = model_->coupling(node_i, node_j);
  if (c < 0) not_coupled(node_i, node_j);
  add_coupled_block(c, block);
}

void TangentAccumulator::add_coupled_block(int coupling, const Eigen::Matrix3d& block) {
  if (values_ == nullptr) return;
  const int* index = &model_->block_value_index[static_cast<size_t>(9 * coupling)];
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) {
      const int v = index[3 * r + col];
      if (v >= 0) values_[v] += block(r, col);
    }
  }
}

void TangentAccumulator::add_pair(int node_i, int node_j, const model::Matrix6d& k) {
  if (values_ == nullptr) return;
  add_block(node_i, node_i, k.block<3, 3>(0, 0));
  add_block(node_i, node_j, k.block<3, 3>(0, 3));
  add_block(node_j, node_i, k.block<3, 3>(3, 0));
  add_block(node_j, node_j, k.block<3, 3>(3, 3));
}

void TangentAccumulator::add_coupled_pair(const std::array<int, 4>& c, const model::Matrix6d& k) {
  if (values_ == nullptr) return;
  add_coupled_block(c[0], k.block<3, 3>(0, 0));
  add_coupled_block(c[1], k.block<3, 3>(0, 3));
  add_coupled_block(c[2], k.block<3, 3>(3, 0));
  add_coupled_block(c[3], k.block<3, 3>(3, 3));
}

std::array<int, 4> TangentAccumulator::pair_couplings(const NonlinearFrameModel& model, int node_i,
                                                      int node_j) {
  const std::array<int, 4> c{model.coupling(node_i, node_i), model.coupling(node_i, node_j),
                             model.coupling(node_j, node_i), model.coupling(node_j, node_j)};
  for (size_t k = 0; k < 4; ++k) {
    if (c[k] < 0) not_coupled(k < 2 ? node_i : node_j, k % 2 == 0 ? node_i : node_j);
  }
  return c;
}

}  // namespace ropegrip::twin
