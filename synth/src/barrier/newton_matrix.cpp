// The Newton matrix of the barrier (docs/design.md §4): its sparse pattern, the per-block
// kernels that form each block's dense contribution, the assembly into CHOLMOD's values and the
// factorisation with its regularisation and damping.

#include "workspace.hpp"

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

Barrier::Barrier(const IProblem& ip) : ip_(ip), sys_(ip.nv, hessian_pattern(ip)) {
  work_.resize(ip.blocks.size());
  std::size_t scratch = 0;
  int max_vars = 0;
  for (const IBlock& b : ip.blocks) {
    const int v = static_cast<int>(b.vars.size());
    max_vars = std::max(max_vars, v);
    scratch = std::max(scratch, static_cast<std::size_t>(b.size) * b.size * v);
  }
  std::vector<std::vector<int>> pos = sys_.pair_positions(block_var_sets(ip));
  for (std::size_t k = 0; k < ip.blocks.size(); ++k) work_[k].hpos = std::move(pos[k]);
  g_buf_.resize(scratch);
  gt_buf_.resize(2 * scratch);  // gram_kernel keeps K and L⁻¹K side by side
  diag_pos_.resize(ip.nv);
  for (int j = 0; j < ip.nv; ++j) diag_pos_[j] = sys_.position(j, j);
  for (int a = 0; a < max_vars; ++a) identity_cols_.push_back(a);
  for (int j = 0; j < ip.nv; ++j) all_vars_.push_back(j);
  for (std::size_t k = 0; k < ip.blocks.size(); ++k) all_blocks_.push_back(static_cast<int>(k));
  dir_.dx = Vec::Zero(ip.nv);
  dir_.dX.resize(ip.blocks.size());
  dir_.dZ.resize(ip.blocks.size());
}

void Barrier::derivatives(double t) {
  g_ = t * ip_.c;
  double* vals = sys_.values();
  std::fill(vals, vals + sys_.nnz(), 0.0);
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    const int v = static_cast<int>(b.vars.size());
    block_kernel(k, identity_cols_.data(), v);
    for (int a = 0; a < v; ++a) g_(b.vars[a]) += tr_(a);
    const auto& hpos = work_[k].hpos;
    std::size_t idx = 0;
    for (int a = 0; a < v; ++a)
      for (int q = 0; q <= a; ++q) vals[hpos[idx++]] += 0.5 * (h_(a, q) + h_(q, a));
  }
  for (int j = 0; j < ip_.nv; ++j) {
    double gj = 0.0, hj = 0.0;
    bound_terms(j, gj, hj);
    g_(j) += gj;
    vals[diag_pos_[j]] += hj;
  }
}

Mat Barrier::dense_hessian() {
  Mat H = Mat::Zero(ip_.nv, ip_.nv);
  for (int col = 0; col < ip_.nv; ++col)
    for (int row = col; row < ip_.nv; ++row) {
      const int p = sys_.position(row, col);
      if (p >= 0) H(row, col) = H(col, row) = sys_.values()[p];
    }
  return H;
}

bool Barrier::factorize() {
  ++factor_generation_;
  matrix_scale_ = 1.0;  // a new factor is of the matrix as assembled
  regularized_ = false;
  damped_ = false;
  if (sys_.factorize()) return true;
  regularized_ = true;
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

bool Barrier::damp_factor() {
  double* vals = sys_.values();
  double top = 0.0;
  for (int j = 0; j < ip_.nv; ++j) top = std::max(top, vals[diag_pos_[j]]);
  if (!(top > 0.0)) return false;
  const double delta = kDamping * top;
  std::vector<double> diag(ip_.nv);
  for (int j = 0; j < ip_.nv; ++j) {
    diag[j] = vals[diag_pos_[j]];
    vals[diag_pos_[j]] += delta;
  }
  const bool ok = refactor();
  for (int j = 0; j < ip_.nv; ++j) vals[diag_pos_[j]] = diag[j];  // the values as before, exactly
  damped_ = ok;
  return ok;
}

bool Barrier::refactor() {
  const double scale = matrix_scale_;
  const bool was_regularized = regularized_;
  const bool ok = factorize();
  matrix_scale_ = scale;
  regularized_ = regularized_ || was_regularized;
  return ok;
}

void Barrier::prepare_block(std::size_t k) {
  BlockWork& w = work_[k];
  const int n = ip_.blocks[k].size;
  w.Li.setIdentity(n, n);
  w.llt.matrixL().solveInPlace(w.Li);
  w.S.noalias() = w.Li.transpose() * w.Li;
  xllt_.compute(w.X);
  w.gram = xllt_.info() == Eigen::Success;
  if (w.gram) {
    w.R = xllt_.matrixL();
    w.Rt = w.R.transpose();
  }
}

void Barrier::reuse_barrier_matrix(double mu0) {
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) prepare_block(k);
  p_ = g_;
  matrix_scale_ = mu0;
}

bool Barrier::pd_matrix() {
  assemble_pd_matrix();
  return factorize();
}

void Barrier::assemble_pd_matrix() {
  p_ = Vec::Zero(ip_.nv);
  double* vals = sys_.values();
  std::fill(vals, vals + sys_.nnz(), 0.0);
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    BlockWork& w = work_[k];
    const int v = static_cast<int>(b.vars.size());
    prepare_block(k);
    if (w.gram)
      gram_kernel(k, v, w);
    else
      pd_kernel(k, v, w.X, w.S);  // X lost definiteness to rounding: the product form
    for (int a = 0; a < v; ++a) p_(b.vars[a]) += tr_(a);
    std::size_t idx = 0;
    for (int a = 0; a < v; ++a)
      for (int q = 0; q <= a; ++q) vals[w.hpos[idx++]] += h_(a, q);
  }
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) {
      const double z = x_(j) - ip_.lower(j);
      p_(j) -= 1.0 / z;
      vals[diag_pos_[j]] += wl_(j) / z;
    }
    if (std::isfinite(ip_.upper(j))) {
      const double z = ip_.upper(j) - x_(j);
      p_(j) += 1.0 / z;
      vals[diag_pos_[j]] += wu_(j) / z;
    }
  }
}

void Barrier::pd_kernel(std::size_t k, int count, const Mat& left, const Mat& right) {
  const IBlock& b = ip_.blocks[k];
  const int n = b.size;
  Eigen::Map<Mat> Y(g_buf_.data(), static_cast<Eigen::Index>(n) * n, count);
  Eigen::Map<Mat> GT(gt_buf_.data(), static_cast<Eigen::Index>(n) * n, count);
  tr_.resize(count);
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
    tr_(i) = Gi.trace();
  }
  // h_ is symmetric (tr(F_i L F_j R) = tr(F_j L F_i R) for symmetric L, R): only its lower
  // triangle is formed and read.
  h_.resize(count, count);
  // A sum over the coefficients' row supports needs ~4x fewer products on the FJRM rule blocks
  // (7 % fewer instructions in all), but its different rounding sent the fjrm-z2 row from
  // optimal in 20 iterations to a stall at 47 (benchmark of 2013ecf): the GEMM stays.
  h_.triangularView<Eigen::Lower>() = Y.transpose() * GT;  // half the GEMM
}

void Barrier::gram_kernel(std::size_t k, int count, const BlockWork& w) {
  const IBlock& b = ip_.blocks[k];
  const int n = b.size;
  Eigen::Map<Mat> H(g_buf_.data(), static_cast<Eigen::Index>(n) * n, count);
  // Variables without a low-rank form: K_i = F_i R as consecutive n × n blocks of one
  // n × (n·dense) matrix (column-major), so that L⁻¹ K is a single GEMM.
  dense_vars_.clear();
  u_.resize(n);
  v_.resize(n);
  tr_.resize(count);
  for (int i = 0; i < count; ++i) {
    tr_(i) = trace_product(b.F[i], w.S);
    const auto& cover = b.cover[i];
    if (cover.empty()) {
      auto Ki = Eigen::Map<Mat>(gt_buf_.data(), n, static_cast<Eigen::Index>(n) * count)
                    .middleCols(static_cast<Eigen::Index>(dense_vars_.size()) * n, n);
      Ki.setZero();
      for (const Entry& e : b.F[i]) {
        Ki.row(e.row) += e.value * w.Rt.col(e.col).transpose();
        if (e.row != e.col) Ki.row(e.col) += e.value * w.Rt.col(e.row).transpose();
      }
      dense_vars_.push_back(i);
      continue;
    }
    // L⁻¹ F R = Σ_s (L⁻¹ e_s)(Rᵀ g_s)ᵀ + (L⁻¹ g_s)(e_sᵀ R): two outer products per term,
    // as plain loops over contiguous columns (Li, Rᵀ column-major; Eigen's expression
    // overhead at n = 6–12 cost more than the arithmetic).
    double* h = H.col(i).data();
    std::fill(h, h + static_cast<std::size_t>(n) * n, 0.0);
    double* u = u_.data();
    double* v = v_.data();
    const double* li = w.Li.data();
    const double* rt = w.Rt.data();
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
  if (!dense_vars_.empty()) {
    // An explicit L⁻¹ and a GEMM, not a triangular solve: Eigen's TRSM at n = 8–12 took a
    // quarter of the FJRM solve.
    const Eigen::Index cols = static_cast<Eigen::Index>(n) * static_cast<Eigen::Index>(dense_vars_.size());
    Eigen::Map<Mat> K(gt_buf_.data(), n, cols);
    Eigen::Map<Mat> LK(gt_buf_.data() + static_cast<std::size_t>(n) * cols, n, cols);
    LK.noalias() = w.Li * K;
    for (std::size_t d = 0; d < dense_vars_.size(); ++d)
      Eigen::Map<Mat>(H.col(dense_vars_[d]).data(), n, n) = LK.middleCols(static_cast<Eigen::Index>(d) * n, n);
  }
  h_.resize(count, count);
  h_.triangularView<Eigen::Lower>() = H.transpose() * H;
}

void Barrier::block_kernel(std::size_t k, const int* cols, int count) {
  const IBlock& b = ip_.blocks[k];
  const int n = b.size;
  S_.setIdentity(n, n);
  work_[k].llt.solveInPlace(S_);
  Eigen::Map<Mat> G(g_buf_.data(), static_cast<Eigen::Index>(n) * n, count);
  Eigen::Map<Mat> GT(gt_buf_.data(), static_cast<Eigen::Index>(n) * n, count);
  tr_.resize(count);
  for (int i = 0; i < count; ++i) {
    // G_i = S F_i from F_i's entries: column c of F_i holds value at row r, and the mirror.
    Eigen::Map<Mat> Gi(G.col(i).data(), n, n);
    Gi.setZero();
    for (const Entry& e : b.F[cols[i]]) {
      Gi.col(e.col) += e.value * S_.col(e.row);
      if (e.row != e.col) Gi.col(e.row) += e.value * S_.col(e.col);
    }
    tr_(i) = Gi.trace();  // ∂(−log det Z)/∂x = tr(S F)
    Eigen::Map<Mat>(GT.col(i).data(), n, n) = Gi.transpose();
  }
  h_.noalias() = G.transpose() * GT;
}

}  // namespace tsobs::synth::barrier
