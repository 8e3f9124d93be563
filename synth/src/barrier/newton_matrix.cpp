#include "newton_matrix.hpp"

#include "refinement.hpp"

#include <algorithm>
#include <cmath>

namespace tsobs::synth::barrier {
namespace {

/// rows[j]: j and the variables i > j that share a block with j, ascending (the lower pattern of
/// the Newton matrix by column). Built variable by variable over the blocks that contain it, with
/// a marker against repeats: P's variables meet each other in every rule block, and collecting
/// the repeats first (then sort + unique) cost more than the pattern itself.
std::vector<std::vector<int>> hessian_pattern(const IProblem& ip) {
  const Incidence blocks_of = incidence(block_var_sets(ip), ip.nv, [](int v) { return v; });
  std::vector<std::vector<int>> rows(ip.nv);
  std::vector<int> seen(ip.nv, -1);
  for (int j = 0; j < ip.nv; ++j) {
    std::vector<int>& row = rows[j];
    row.push_back(j);  // diagonal: bounds, regularisation
    seen[j] = j;
    for (int e = blocks_of.start[j]; e < blocks_of.start[j + 1]; ++e)
      for (int i : ip.blocks[blocks_of.members[e].first].vars)
        if (i > j && seen[i] != j) {
          seen[i] = j;
          row.push_back(i);
        }
    std::sort(row.begin(), row.end());
  }
  return rows;
}

}  // namespace

NewtonMatrix::NewtonMatrix(const IProblem& ip, const BarrierOptions& opt)
    : ip_(ip),
      damping_(opt.damping),
      refinement_steps_(opt.refinement_steps),
      sys_(ip.nv, hessian_pattern(ip), opt.border_density, opt.border_max),
      hpos_(sys_.pair_positions(block_var_sets(ip))) {
  std::size_t scratch = 0;
  for (const IBlock& b : ip.blocks)
    scratch = std::max(scratch, static_cast<std::size_t>(b.size) * b.size * b.vars.size());
  k_.g_buf.resize(scratch);
  k_.gt_buf.resize(2 * scratch);  // gram_kernel keeps K and L⁻¹K side by side
  diag_pos_.resize(ip.nv);
  for (int j = 0; j < ip.nv; ++j) diag_pos_[j] = sys_.position(j, j);
}

void NewtonMatrix::assemble_barrier(const PrimalIterate& pt, double t, Vec& g) {
  g = t * ip_.c;
  double* vals = sys_.values();
  std::fill(vals, vals + sys_.nnz(), 0.0);
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    const int v = static_cast<int>(b.vars.size());
    block_kernel(b, pt.block(k).llt, v);
    for (int a = 0; a < v; ++a) g(b.vars[a]) += k_.tr(a);
    const auto& hpos = hpos_[k];
    std::size_t idx = 0;
    for (int a = 0; a < v; ++a)
      for (int q = 0; q <= a; ++q) vals[hpos[idx++]] += 0.5 * (k_.h(a, q) + k_.h(q, a));
  }
  for (int j = 0; j < ip_.nv; ++j) {
    double gj = 0.0, hj = 0.0;
    pt.bound_terms(j, gj, hj);
    g(j) += gj;
    vals[diag_pos_[j]] += hj;
  }
}

void NewtonMatrix::assemble_pd(const PrimalIterate& pt, const DualIterate& dual, std::vector<BlockFactors>& factors,
                               Vec& p) {
  p = Vec::Zero(ip_.nv);
  double* vals = sys_.values();
  std::fill(vals, vals + sys_.nnz(), 0.0);
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    BlockFactors& f = factors[k];
    const int v = static_cast<int>(b.vars.size());
    prepare_factors(pt.block(k), dual.X[k], f, xllt_);
    if (f.gram)
      gram_kernel(b, v, f);
    else
      pd_kernel(b, v, dual.X[k], f.S);  // X lost definiteness to rounding: the product form
    for (int a = 0; a < v; ++a) p(b.vars[a]) += k_.tr(a);
    add_lower(k, v);
  }
  const Vec& x = pt.x();
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) {
      const double z = x(j) - ip_.lower(j);
      p(j) -= 1.0 / z;
      vals[diag_pos_[j]] += dual.wl(j) / z;
    }
    if (std::isfinite(ip_.upper(j))) {
      const double z = ip_.upper(j) - x(j);
      p(j) += 1.0 / z;
      vals[diag_pos_[j]] += dual.wu(j) / z;
    }
  }
}

void NewtonMatrix::assemble_dual_metric(const DualIterate& dual) {
  double* vals = sys_.values();
  std::fill(vals, vals + sys_.nnz(), 0.0);
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const int v = static_cast<int>(ip_.blocks[k].vars.size());
    pd_kernel(ip_.blocks[k], v, dual.X[k], dual.X[k]);
    add_lower(k, v);
  }
  for (int j = 0; j < ip_.nv; ++j) vals[diag_pos_[j]] += dual.wl(j) * dual.wl(j) + dual.wu(j) * dual.wu(j);
}

void NewtonMatrix::add_lower(std::size_t k, int count) {
  double* vals = sys_.values();
  const auto& hpos = hpos_[k];
  std::size_t idx = 0;
  for (int a = 0; a < count; ++a)
    for (int q = 0; q <= a; ++q) vals[hpos[idx++]] += k_.h(a, q);
}

bool NewtonMatrix::factorize() {
  ++state_.generation;
  state_.scale = 1.0;  // a new factor is of the matrix as assembled
  state_.regularized = false;
  state_.damped = false;
  if (sys_.factorize()) return true;
  state_.regularized = true;
  double scale = 1.0;
  for (int j = 0; j < ip_.nv; ++j) scale = std::max(scale, std::abs(sys_.values()[diag_pos_[j]]));
  double added = 0.0;
  for (double delta = 1e-12 * scale; delta <= 1e-4 * scale; delta *= 100.0) {
    for (int j = 0; j < ip_.nv; ++j) sys_.values()[diag_pos_[j]] += delta - added;
    added = delta;
    if (sys_.factorize()) return true;
  }
  return false;
}

bool NewtonMatrix::damp_factor() {
  double* vals = sys_.values();
  double top = 0.0;
  for (int j = 0; j < ip_.nv; ++j) top = std::max(top, vals[diag_pos_[j]]);
  if (!(top > 0.0)) return false;
  const double delta = damping_ * top;
  std::vector<double> diag(ip_.nv);
  for (int j = 0; j < ip_.nv; ++j) {
    diag[j] = vals[diag_pos_[j]];
    vals[diag_pos_[j]] += delta;
  }
  const bool ok = refactor();
  for (int j = 0; j < ip_.nv; ++j) vals[diag_pos_[j]] = diag[j];  // the values as before, exactly
  state_.damped = ok;
  return ok;
}

bool NewtonMatrix::refactor() {
  const double scale = state_.scale;
  const bool was_regularized = state_.regularized;
  const bool ok = factorize();
  state_.scale = scale;
  state_.regularized = state_.regularized || was_regularized;
  return ok;
}

Vec NewtonMatrix::solve(const Vec& b) { return refined_solve(sys_, b, refinement_steps_); }

Mat NewtonMatrix::dense() {
  Mat H = Mat::Zero(ip_.nv, ip_.nv);
  for (int col = 0; col < ip_.nv; ++col)
    for (int row = col; row < ip_.nv; ++row) {
      const int p = sys_.position(row, col);
      if (p >= 0) H(row, col) = H(col, row) = sys_.values()[p];
    }
  return H;
}

void NewtonMatrix::block_kernel(const IBlock& b, const Eigen::LLT<Mat>& llt, int count) {
  const int n = b.size;
  k_.S.setIdentity(n, n);
  llt.solveInPlace(k_.S);
  Eigen::Map<Mat> G(k_.g_buf.data(), static_cast<Eigen::Index>(n) * n, count);
  Eigen::Map<Mat> GT(k_.gt_buf.data(), static_cast<Eigen::Index>(n) * n, count);
  k_.tr.resize(count);
  for (int i = 0; i < count; ++i) {
    // G_i = S F_i from F_i's entries: column c of F_i holds value at row r, and the mirror.
    Eigen::Map<Mat> Gi(G.col(i).data(), n, n);
    Gi.setZero();
    for (const Entry& e : b.F[i]) {
      Gi.col(e.col) += e.value * k_.S.col(e.row);
      if (e.row != e.col) Gi.col(e.row) += e.value * k_.S.col(e.col);
    }
    k_.tr(i) = Gi.trace();  // ∂(−log det Z)/∂x = tr(S F)
    Eigen::Map<Mat>(GT.col(i).data(), n, n) = Gi.transpose();
  }
  k_.h.noalias() = G.transpose() * GT;
}

void NewtonMatrix::pd_kernel(const IBlock& b, int count, const Mat& left, const Mat& right) {
  const int n = b.size;
  Eigen::Map<Mat> Y(k_.g_buf.data(), static_cast<Eigen::Index>(n) * n, count);
  Eigen::Map<Mat> GT(k_.gt_buf.data(), static_cast<Eigen::Index>(n) * n, count);
  k_.tr.resize(count);
  for (int i = 0; i < count; ++i) {
    Eigen::Map<Mat> Yi(Y.col(i).data(), n, n);
    // (R F_i)ᵀ = F_i R, formed by rows (R symmetric: row c of R is its column c): no
    // transpose pass.
    Eigen::Map<Mat> Gi(GT.col(i).data(), n, n);
    Yi.setZero();
    Gi.setZero();
    for (const Entry& e : b.F[i]) {
      Yi.col(e.col) += e.value * left.col(e.row);
      Gi.row(e.row) += e.value * right.col(e.col).transpose();
      if (e.row != e.col) {
        Yi.col(e.row) += e.value * left.col(e.col);
        Gi.row(e.col) += e.value * right.col(e.row).transpose();
      }
    }
    k_.tr(i) = Gi.trace();
  }
  // k_.h is symmetric (tr(F_i L F_j R) = tr(F_j L F_i R) for symmetric L, R): only its lower
  // triangle is formed and read.
  k_.h.resize(count, count);
  // A GEMM, not a sum over the coefficients' row supports: that sum needs fewer products, but its
  // different rounding turns converging runs into stalls.
  k_.h.triangularView<Eigen::Lower>() = Y.transpose() * GT;  // half the GEMM
}

void NewtonMatrix::gram_kernel(const IBlock& b, int count, const BlockFactors& f) {
  const int n = b.size;
  Eigen::Map<Mat> H(k_.g_buf.data(), static_cast<Eigen::Index>(n) * n, count);
  // Variables without a low-rank form: K_i = F_i R as consecutive n × n blocks of one
  // n × (n·dense) matrix (column-major), so that L⁻¹ K is a single GEMM.
  k_.dense_vars.clear();
  k_.u.resize(n);
  k_.v.resize(n);
  k_.tr.resize(count);
  for (int i = 0; i < count; ++i) {
    k_.tr(i) = trace_product(b.F[i], f.S);
    const auto& cover = b.cover[i];
    if (cover.empty()) {
      auto Ki = Eigen::Map<Mat>(k_.gt_buf.data(), n, static_cast<Eigen::Index>(n) * count)
                    .middleCols(static_cast<Eigen::Index>(k_.dense_vars.size()) * n, n);
      Ki.setZero();
      for (const Entry& e : b.F[i]) {
        Ki.row(e.row) += e.value * f.Rt.col(e.col).transpose();
        if (e.row != e.col) Ki.row(e.col) += e.value * f.Rt.col(e.row).transpose();
      }
      k_.dense_vars.push_back(i);
      continue;
    }
    // L⁻¹ F R = Σ_s (L⁻¹ e_s)(Rᵀ g_s)ᵀ + (L⁻¹ g_s)(e_sᵀ R): two outer products per term,
    // as plain loops over contiguous columns (Li, Rᵀ column-major; Eigen's expression
    // overhead at n = 6–12 costs more than the arithmetic).
    double* h = H.col(i).data();
    std::fill(h, h + static_cast<std::size_t>(n) * n, 0.0);
    double* u = k_.u.data();
    double* v = k_.v.data();
    const double* li = f.Li.data();
    const double* rt = f.Rt.data();
    for (const CoverTerm& t : cover) {
      std::fill(u, u + n, 0.0);
      std::fill(v, v + n, 0.0);
      for (const auto& [j, value] : t.g) {
        const double* lj = li + static_cast<std::size_t>(j) * n;  // column j of L⁻¹
        const double* rj = rt + static_cast<std::size_t>(j) * n;  // row j of R
        for (int q = 0; q < n; ++q) {
          u[q] += value * lj[q];
          v[q] += value * rj[q];
        }
      }
      const double* ls = li + static_cast<std::size_t>(t.s) * n;
      const double* rs = rt + static_cast<std::size_t>(t.s) * n;
      for (int c = 0; c < n; ++c) {
        const double a = v[c], bb = rs[c];
        double* hc = h + static_cast<std::size_t>(c) * n;
        for (int q = 0; q < n; ++q) hc[q] += a * ls[q] + bb * u[q];
      }
    }
  }
  if (!k_.dense_vars.empty()) {
    // An explicit L⁻¹ and a GEMM, not a triangular solve: at n = 8–12 Eigen's TRSM costs far
    // more.
    const Eigen::Index cols = static_cast<Eigen::Index>(n) * static_cast<Eigen::Index>(k_.dense_vars.size());
    Eigen::Map<Mat> K(k_.gt_buf.data(), n, cols);
    Eigen::Map<Mat> LK(k_.gt_buf.data() + static_cast<std::size_t>(n) * cols, n, cols);
    LK.noalias() = f.Li * K;
    for (std::size_t d = 0; d < k_.dense_vars.size(); ++d)
      Eigen::Map<Mat>(H.col(k_.dense_vars[d]).data(), n, n) = LK.middleCols(static_cast<Eigen::Index>(d) * n, n);
  }
  k_.h.resize(count, count);
  k_.h.triangularView<Eigen::Lower>() = H.transpose() * H;
}

}  // namespace tsobs::synth::barrier
