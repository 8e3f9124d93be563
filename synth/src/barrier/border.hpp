#pragma once
// The dense border of the Newton matrix (docs/design.md §4), eliminated by its Schur complement.
//
// A few variables (P and γ in the observer problems, and phase 1's s) share a block with nearly
// every other variable: the Newton matrix is an arrowhead [A_s B; Bᵀ E] with a sparse (in the
// observer problems block-diagonal: W_i meets only W_i) A_s and nb dense border columns.
// Factorised as a whole, CHOLMOD's simplicial (up-looking) factorisation computes each border
// row of L by a sparse triangular solve that reads all of L's columns: nb passes over the whole
// factor per factorisation, through memory once L outgrows the cache. So CHOLMOD factorises A_s
// alone and the border is eliminated by its Schur complement:
//   Y = A_s⁻¹ B (one CHOLMOD solve with nb right-hand sides), S = E − Bᵀ Y (dense nb × nb,
//   Eigen's LDLᵀ with symmetric pivoting), and A x = b is solved by u = A_s⁻¹ b_s,
//   x_b = S⁻¹ (b_b − Bᵀ u), x_s = u − Y x_b.
// Mathematically the factor of the whole matrix in the same order (border last); the sums are
// formed in another order, and the refinement works against the assembled matrix either way
// (where the Newton matrix is ill-conditioned beyond 1/u, see BarrierOptions::collapse, that
// other order takes other steps). The timings: benchmarks/results/barrier-notes.md.
// Not used when the border is more than a quarter of the variables (fjrm z2, the reduced
// formulation: there the whole matrix is nearly dense and small).

#include "tsobs/synth/lmi.hpp"

#include <cholmod.h>

#include <vector>

namespace tsobs::synth::barrier {

/// The dense border variables (ascending) of the pattern `lower` (lower[j]: rows i >= j of
/// column j) of size n: those sharing a block with at least density·n variables; none when they
/// are more than max_size or a quarter of all (BarrierOptions::border_density, border_max).
std::vector<int> dense_border(const std::vector<std::vector<int>>& lower, int n, double density, int max_size);

/// The border's Schur complement, for a matrix stored permuted (sparse part first, border
/// last) as its upper triangle, whose sparse part A_s is factorised by CHOLMOD.
class DenseBorder {
 public:
  /// ns: size of the sparse part, nb: border variables; cm: the caller's CHOLMOD session.
  DenseBorder(cholmod_common& cm, int ns, int nb);
  DenseBorder(const DenseBorder&) = delete;
  DenseBorder& operator=(const DenseBorder&) = delete;
  ~DenseBorder();

  int size() const { return nb_; }
  /// After A_s is factorised (L): Y = A_s⁻¹ B and the factor of S = E − Bᵀ Y, from the whole
  /// permuted upper triangle A. False on a zero pivot of S or a failed solve.
  bool factorize(const cholmod_sparse& A, cholmod_factor* L);
  /// x = A⁻¹ b (both in permuted order, b in a dense of ns + nb rows); X, Y, E are CHOLMOD's
  /// solve2 workspaces. False when CHOLMOD's solve fails.
  bool solve(cholmod_factor* L, cholmod_dense* b, cholmod_dense** X, cholmod_dense** Y, cholmod_dense** E, double* x);

 private:
  cholmod_common& cm_;
  int ns_ = 0;                  ///< n − nb
  int nb_ = 0;                  ///< border variables (the last nb_ permuted indices)
  cholmod_dense* Bd_ = nullptr; ///< B, dense ns × nb
  cholmod_dense* Yd_ = nullptr; ///< Y = A_s⁻¹ B (and CHOLMOD's workspaces for it)
  cholmod_dense* Ybw_ = nullptr;
  cholmod_dense* Ebw_ = nullptr;
  Eigen::LDLT<Mat> ldlt_;       ///< S = E − Bᵀ Y
};

}  // namespace tsobs::synth::barrier
