#include "linear_system.hpp"

#include "problem.hpp"

#include <algorithm>
#include <limits>
#include <new>
#include <stdexcept>

namespace tsobs::synth::barrier {

LinearSystem::LinearSystem(int n, const std::vector<std::vector<int>>& rows_of_col, double border_density,
                           int border_max)
    : n_(n) {
  cholmod_start(&cm_);
  cm_.print = 0;  // failures are reported through our status, not printed
  try {
    const std::vector<int> border = dense_border(rows_of_col, n, border_density, border_max);
    const int nb = static_cast<int>(border.size());
    const int ns = n - nb;
    const std::vector<int> perm = nb == 0 ? fill_reducing_order(rows_of_col, n) : order_with_border_last(rows_of_col, border);
    pinv_.assign(n, 0);
    for (int k = 0; k < n; ++k) pinv_[perm[k]] = k;
    std::vector<std::vector<int>> upper(n);  // upper[c]: rows r <= c of the permuted matrix
    std::size_t nnz = 0;
    for (int j = 0; j < n; ++j)
      for (int i : rows_of_col[j]) {
        const int a = pinv_[i], b = pinv_[j];
        upper[std::max(a, b)].push_back(std::min(a, b));
        ++nnz;
      }
    for (auto& r : upper) std::sort(r.begin(), r.end());
    A_ = pattern_matrix(upper, nnz, 1);
    cm_.nmethods = 1;
    cm_.method[0].ordering = CHOLMOD_NATURAL;
    cm_.postorder = 0;  // a postordering would be a permutation again
    if (nb == 0) {
      L_ = cholmod_analyze(A_, &cm_);
      if (L_ == nullptr) throw std::runtime_error("barrier backend: CHOLMOD symbolic analysis failed");
    } else {
      // The leading ns columns of the permuted upper triangle hold only rows < ns: they are
      // the sparse part, read in place (a header over A_'s arrays, never freed as a matrix).
      As_ = *A_;
      As_.nrow = As_.ncol = static_cast<std::size_t>(ns);
      As_.nzmax = static_cast<std::size_t>(static_cast<const int*>(A_->p)[ns]);
      L_ = cholmod_analyze(&As_, &cm_);
      if (L_ == nullptr) throw std::runtime_error("barrier backend: CHOLMOD symbolic analysis failed");
      border_.emplace(cm_, ns, nb);
    }
  } catch (...) {
    border_.reset();
    cholmod_free_factor(&L_, &cm_);
    cholmod_free_sparse(&A_, &cm_);
    cholmod_finish(&cm_);
    throw;
  }
}

LinearSystem::~LinearSystem() {
  for (cholmod_dense** d : {&B_, &P_, &X_, &Y_, &E_}) cholmod_free_dense(d, &cm_);
  border_.reset();
  cholmod_free_factor(&L_, &cm_);
  cholmod_free_sparse(&A_, &cm_);
  cholmod_finish(&cm_);
}

int LinearSystem::position(int row, int col) const {
  const int r = std::min(pinv_[row], pinv_[col]);
  const int c = std::max(pinv_[row], pinv_[col]);
  const int* Ap = static_cast<const int*>(A_->p);
  const int* Ai = static_cast<const int*>(A_->i);
  const int* first = Ai + Ap[c];
  const int* last = Ai + Ap[c + 1];
  const int* it = std::lower_bound(first, last, r);
  return (it != last && *it == r) ? static_cast<int>(it - Ai) : -1;
}

std::vector<std::vector<int>> LinearSystem::pair_positions(const std::vector<const std::vector<int>*>& sets) const {
  const int* Ap = static_cast<const int*>(A_->p);
  const int* Ai = static_cast<const int*>(A_->i);
  std::vector<std::vector<int>> out(sets.size());
  for (std::size_t k = 0; k < sets.size(); ++k) out[k].assign(sets[k]->size() * (sets[k]->size() + 1) / 2, -1);
  const Incidence by_column = incidence(sets, n_, [&](int v) { return pinv_[v]; });
  std::vector<int> where(n_, -1);
  for (int c = 0; c < n_; ++c) {
    if (by_column.start[c] == by_column.start[c + 1]) continue;
    for (int p = Ap[c]; p < Ap[c + 1]; ++p) where[Ai[p]] = p;
    for (int e = by_column.start[c]; e < by_column.start[c + 1]; ++e) {
      const auto [k, a] = by_column.members[e];
      const std::vector<int>& vars = *sets[k];
      for (std::size_t q = 0; q < vars.size(); ++q) {
        const int r = pinv_[vars[q]];
        if (r > c) continue;  // that pair belongs to column r (distinct variables: r == c iff q == a)
        const std::size_t hi = std::max<std::size_t>(a, q), lo = std::min<std::size_t>(a, q);
        out[k][hi * (hi + 1) / 2 + lo] = where[r];
      }
    }
    for (int p = Ap[c]; p < Ap[c + 1]; ++p) where[Ai[p]] = -1;
  }
  return out;
}

bool LinearSystem::factorize() {
  const int ok = cholmod_factorize(border_ ? &As_ : A_, L_, &cm_);
  if (ok == 0 || cm_.status != CHOLMOD_OK || L_->minor != L_->n) return false;
  return !border_ || border_->factorize(*A_, L_);
}

Vec LinearSystem::solve(const Vec& b) {
  ensure_dense();
  permute_in(b, B_);
  Vec x(n_);
  if (border_) {
    if (border_->solve(L_, B_, &X_, &Y_, &E_, static_cast<double*>(P_->x)))
      permute_out(P_, x);  // P_ as scratch for the permuted solution
    else
      x.setConstant(std::numeric_limits<double>::quiet_NaN());
    return x;
  }
  if (!cholmod_solve2(CHOLMOD_A, L_, B_, nullptr, &X_, nullptr, &Y_, &E_, &cm_) || X_ == nullptr) {
    x.setConstant(std::numeric_limits<double>::quiet_NaN());
  } else {
    permute_out(X_, x);
  }
  return x;
}

Vec LinearSystem::multiply(const Vec& x) {
  ensure_dense();
  permute_in(x, B_);
  double one[2] = {1.0, 0.0}, zero[2] = {0.0, 0.0};
  cholmod_sdmult(A_, 0, one, zero, B_, P_, &cm_);
  Vec y(n_);
  permute_out(P_, y);
  return y;
}

std::vector<int> LinearSystem::order_with_border_last(const std::vector<std::vector<int>>& lower, const std::vector<int>& border) {
  std::vector<int> local(n_, 0), sparse_vars;
  for (int j : border) local[j] = -1;
  for (int j = 0; j < n_; ++j)
    if (local[j] == 0) {
      local[j] = static_cast<int>(sparse_vars.size());
      sparse_vars.push_back(j);
    }
  std::vector<std::vector<int>> sub(sparse_vars.size());
  for (std::size_t c = 0; c < sparse_vars.size(); ++c)
    for (int i : lower[sparse_vars[c]])
      if (local[i] >= 0) sub[c].push_back(local[i]);
  std::vector<int> perm;
  perm.reserve(n_);
  for (int k : fill_reducing_order(sub, static_cast<int>(sparse_vars.size()))) perm.push_back(sparse_vars[k]);
  perm.insert(perm.end(), border.begin(), border.end());
  return perm;
}

void LinearSystem::permute_in(const Vec& from, cholmod_dense* to) const {
  double* t = static_cast<double*>(to->x);
  for (int i = 0; i < n_; ++i) t[pinv_[i]] = from(i);
}

void LinearSystem::permute_out(const cholmod_dense* from, Vec& to) const {
  const double* f = static_cast<const double*>(from->x);
  for (int i = 0; i < n_; ++i) to(i) = f[pinv_[i]];
}

cholmod_sparse* LinearSystem::pattern_matrix(const std::vector<std::vector<int>>& cols, std::size_t nnz, int stype) {
  const int n = static_cast<int>(cols.size());
  cholmod_sparse* M = cholmod_allocate_sparse(n, n, nnz, 1, 1, stype, CHOLMOD_REAL, &cm_);
  if (M == nullptr) throw std::bad_alloc();
  int* Mp = static_cast<int*>(M->p);
  int* Mi = static_cast<int*>(M->i);
  double* Mx = static_cast<double*>(M->x);
  std::size_t pos = 0;
  for (int j = 0; j < n; ++j) {
    Mp[j] = static_cast<int>(pos);
    for (int i : cols[j]) {
      Mi[pos] = i;
      Mx[pos] = 0.0;
      ++pos;
    }
  }
  Mp[n] = static_cast<int>(pos);
  return M;
}

std::vector<int> LinearSystem::fill_reducing_order(const std::vector<std::vector<int>>& lower, int n) {
  std::size_t nnz = 0;
  for (const auto& r : lower) nnz += r.size();
  cholmod_sparse* T = pattern_matrix(lower, nnz, -1);
  cholmod_factor* F = cholmod_analyze(T, &cm_);
  cholmod_free_sparse(&T, &cm_);
  if (F == nullptr) throw std::runtime_error("barrier backend: CHOLMOD symbolic analysis failed");
  const int* p = static_cast<const int*>(F->Perm);
  std::vector<int> perm(p, p + n);
  cholmod_free_factor(&F, &cm_);
  return perm;
}

void LinearSystem::ensure_dense() {
  if (B_ == nullptr) B_ = cholmod_allocate_dense(n_, 1, n_, CHOLMOD_REAL, &cm_);
  if (P_ == nullptr) P_ = cholmod_allocate_dense(n_, 1, n_, CHOLMOD_REAL, &cm_);
  if (B_ == nullptr || P_ == nullptr) throw std::bad_alloc();
}

}  // namespace tsobs::synth::barrier
