#pragma once
// The Newton system's sparse factorisation (docs/design.md §4): CHOLMOD behind four operations —
// analyse (the constructor, once per pattern), factorise, solve and multiply. Where the matrix
// has a dense border, its Schur complement is eliminated apart (border.hpp).

#include "border.hpp"
#include "tsobs/synth/lmi.hpp"

#include <cholmod.h>

#include <cstddef>
#include <optional>
#include <vector>

namespace tsobs::synth::barrier {

/// The sparse symmetric Newton matrix (fixed pattern) and its CHOLMOD factor: analysed once,
/// factorised numerically per Newton step (with a dense border: the factor of the rest and the
/// border's Schur complement, DenseBorder).
/// Storage: the matrix permuted by CHOLMOD's fill-reducing order P (chosen once, on the
/// pattern; with a border, the order of the rest followed by the border), upper triangle,
/// analysed in natural order. cholmod_factorize then reads it as it is; with the lower triangle
/// in original order it would transpose and permute it on every factorisation
/// (cholmod_ptranspose). position(), solve() and multiply() take original indices.
class LinearSystem {
 public:
  /// rows_of_col[j]: the rows i >= j of column j of the lower triangle, ascending; the dense
  /// border as dense_border selects it with border_density and border_max.
  LinearSystem(int n, const std::vector<std::vector<int>>& rows_of_col, double border_density, int border_max);
  LinearSystem(const LinearSystem&) = delete;
  LinearSystem& operator=(const LinearSystem&) = delete;
  ~LinearSystem();

  double* values() { return static_cast<double*>(A_->x); }
  std::size_t nnz() const { return static_cast<const int*>(A_->p)[n_]; }
  /// Position of (row, col) (original indices, row >= col) in values(); −1 if not in the pattern.
  int position(int row, int col) const;
  /// position(vars[a], vars[q]) for every pair q <= a of every variable set, in the order
  /// a = 0, 1, …, q = 0 … a (index a(a+1)/2 + q), found column by column of the stored matrix: a
  /// column's rows are scattered into a dense map once, and every pair whose larger permuted
  /// index is that column is read from it — O(nnz + Σ v²), no search per pair.
  std::vector<std::vector<int>> pair_positions(const std::vector<const std::vector<int>*>& sets) const;
  /// Numeric factorisation; false when the matrix is not (numerically) positive definite.
  /// CHOLMOD's simplicial factor is LDLᵀ: like it, this fails only on a zero pivot (a rounding-
  /// level negative pivot of the semidefinite Newton matrix is kept, not regularised).
  bool factorize();
  /// A x = b with the factor alone (refinement.hpp refines it against the assembled A); NaN
  /// entries when CHOLMOD's solve fails.
  Vec solve(const Vec& b);
  /// A·x with the symmetric A stored as its upper triangle.
  Vec multiply(const Vec& x);
  /// Variables eliminated by the border's Schur complement (0: one CHOLMOD factor of the whole).
  int border_size() const { return border_ ? border_->size() : 0; }

 private:
  std::vector<int> order_with_border_last(const std::vector<std::vector<int>>& lower, const std::vector<int>& border);
  /// to(P(i)) = from(i) and back.
  void permute_in(const Vec& from, cholmod_dense* to) const;
  void permute_out(const cholmod_dense* from, Vec& to) const;
  /// A pattern matrix (values 0) with columns cols (ascending rows), symmetric storage stype.
  cholmod_sparse* pattern_matrix(const std::vector<std::vector<int>>& cols, std::size_t nnz, int stype);
  /// CHOLMOD's fill-reducing order (its default choice among its methods) of the pattern of
  /// size n.
  std::vector<int> fill_reducing_order(const std::vector<std::vector<int>>& lower, int n);
  void ensure_dense();

  int n_;
  std::vector<int> pinv_;  ///< original index → position in the permuted matrix
  cholmod_common cm_{};
  cholmod_sparse* A_ = nullptr;
  cholmod_factor* L_ = nullptr;  ///< factor of the whole matrix, or with a border of A_s
  cholmod_dense* B_ = nullptr;  ///< right-hand side / multiply input
  cholmod_dense* P_ = nullptr;  ///< multiply output
  cholmod_dense* X_ = nullptr;  ///< solve2 solution and workspaces (allocated by CHOLMOD)
  cholmod_dense* Y_ = nullptr;
  cholmod_dense* E_ = nullptr;
  cholmod_sparse As_{};         ///< with a border: A_s, a header over A_'s leading columns
  std::optional<DenseBorder> border_;  ///< empty without a dense border (in place: no heap block)
};

}  // namespace tsobs::synth::barrier
