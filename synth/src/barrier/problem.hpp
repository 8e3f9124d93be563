#pragma once
// The barrier's internal problem (docs/design.md §4): the free variables renumbered, each block's
// coefficient matrices as entry lists per local variable (and their low-rank covers), and the
// incidence of variables and blocks that the Newton matrix's pattern is built from.

#include "tsobs/synth/lmi.hpp"

#include <span>
#include <utility>
#include <vector>

namespace tsobs::synth::barrier {

struct Entry {
  int row;
  int col;
  double value;
};

/// The entries of a block's coefficient matrices, one list per local variable, stored in one
/// contiguous array per block: every pass over the blocks (dual residual, directions, Newton
/// matrix, update) reads all lists of a block in turn, and with one heap vector per list those
/// reads would be scattered over the heap.
class EntryLists {
 public:
  EntryLists() = default;
  explicit EntryLists(const std::vector<std::vector<Entry>>& lists) {
    start_.reserve(lists.size() + 1);
    start_.push_back(0);
    std::size_t total = 0;
    for (const auto& l : lists) total += l.size();
    data_.reserve(total);
    for (const auto& l : lists) {
      data_.insert(data_.end(), l.begin(), l.end());
      start_.push_back(data_.size());
    }
  }
  std::span<const Entry> operator[](std::size_t a) const {
    return {data_.data() + start_[a], data_.data() + start_[a + 1]};
  }
  std::size_t size() const { return start_.empty() ? 0 : start_.size() - 1; }

 private:
  std::vector<Entry> data_;
  std::vector<std::size_t> start_;
};

/// One term e_s g_sᵀ + g_s e_sᵀ of a coefficient matrix (IBlock::cover); g_s sparse.
struct CoverTerm {
  int s;
  std::vector<std::pair<int, double>> g;  ///< (index, value)
};

/// A block in internal variables: Z(x) = Z0 − Σ_a x_{vars[a]} F_a (lower triangles).
struct IBlock {
  int size = 0;
  int original = -1;            ///< index in Problem::blocks
  Mat Z0;                       ///< −F_0 − εI − Σ_{excluded j} x_j F_j, lower triangle
  std::vector<int> vars;        ///< internal variable indices, ascending
  EntryLists F;                 ///< per local variable: M-coefficients, row >= col
  /// Per local variable, F written as Σ_s (e_s g_sᵀ + g_s e_sᵀ) over a few pivot indices s (a
  /// cover of its entries), or empty when that form would cost more than the dense one
  /// (gram_kernel, low_rank_form).
  std::vector<std::vector<CoverTerm>> cover;
};

struct IProblem {
  int nv = 0;
  Vec c;
  Vec lower;
  Vec upper;
  std::vector<IBlock> blocks;   ///< only blocks with at least one variable
  std::vector<int> original;    ///< internal → original variable (−1 for the phase-1 s)
  int barrier_parameter = 0;    ///< m = Σ block sizes + finite bounds
};

/// tr(F T) for F given by its lower entries (symmetric) and any square T.
inline double trace_product(std::span<const Entry> F, const Mat& T) {
  double s = 0.0;
  for (const Entry& e : F) s += e.value * (e.row == e.col ? T(e.row, e.row) : T(e.row, e.col) + T(e.col, e.row));
  return s;
}

/// Builds the internal problem: `to_internal[j]` is the internal index of original variable j or
/// −1 (then its value x_full(j) is folded into the constant). `with_s` appends the phase-1
/// variable s (M_k − sI, i.e. Z_k + sI) as the last internal variable.
IProblem build_internal(const Problem& pb, const std::vector<int>& to_internal, const Vec& x_full,
                        bool with_s, const Vec& c_internal);

/// Which (set, local index) pairs each key holds, as compressed lists: the members of key c are
/// members[start[c]] … members[start[c + 1] − 1], in set order. key(v) maps a variable to
/// 0 … keys − 1 (the variable itself, or its permuted index).
struct Incidence {
  std::vector<int> start;
  std::vector<std::pair<int, int>> members;
};
template <class Key>
Incidence incidence(const std::vector<const std::vector<int>*>& sets, int keys, Key key) {
  Incidence inc;
  inc.start.assign(keys + 1, 0);
  for (const std::vector<int>* vars : sets)
    for (int v : *vars) ++inc.start[key(v) + 1];
  for (int c = 0; c < keys; ++c) inc.start[c + 1] += inc.start[c];
  inc.members.resize(inc.start[keys]);
  std::vector<int> next(inc.start.begin(), inc.start.end() - 1);
  for (std::size_t k = 0; k < sets.size(); ++k)
    for (std::size_t a = 0; a < sets[k]->size(); ++a)
      inc.members[next[key((*sets[k])[a])]++] = {static_cast<int>(k), static_cast<int>(a)};
  return inc;
}

/// The variable sets of the blocks, in block order (for incidence and pair_positions).
std::vector<const std::vector<int>*> block_var_sets(const IProblem& ip);

/// Dense M_k(x) (affine part; bilinear terms are rejected before this is used).
Mat block_matrix(const Block& b, const Vec& x);
/// max_k λ_max(M_k(x)) over the blocks of the problem (−inf without blocks).
double worst_lambda_max(const Problem& pb, const Vec& x);

}  // namespace tsobs::synth::barrier
