#pragma once
// Iterative refinement of the Newton system's solve (docs/design.md §4), apart from the
// factorisation it refines (as Ceres keeps its sparse Cholesky and its iterative refiner).

#include "linear_system.hpp"

namespace tsobs::synth::barrier {

/// Solves A x = b with the factor, plus `steps` steps of iterative refinement against the
/// assembled A (BarrierOptions::refinement_steps): near the optimum A is ill-conditioned and the
/// refinement is what keeps the primal–dual residual c + Σ tr(F (X + ΔX)) (= A·dx − rhs after a
/// full step) at rounding level.
Vec refined_solve(LinearSystem& sys, const Vec& b, int steps);

}  // namespace tsobs::synth::barrier
