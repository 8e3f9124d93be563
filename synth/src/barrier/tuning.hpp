#pragma once
// The barrier backend's tuning constants (docs/design.md §4).

namespace tsobs::synth::barrier {

// Newton-decrement threshold λ²/2 for a centring (B&V Algorithm 9.5 uses ε_newton ~ 1e-10).
constexpr double kNewtonTol = 1e-10;
// Below this λ² a non-shrinking decrement is the rounding floor, not slow convergence:
// in the quadratic region λ² is at least halved per step (λ_{k+1} <= 2λ_k² for λ_k < 1/4).
constexpr double kDecrementFloor = 1e-5;
// Damped Newton: for λ < 1/4 the full step is feasible and decreases f for a self-concordant
// barrier (Nesterov & Nemirovski); above it, Armijo backtracking.
constexpr double kQuadraticRegion = 0.25;
constexpr double kArmijo = 0.01;
constexpr double kBacktrack = 0.5;
constexpr double kMinStep = 1e-14;
// Outer update t ← μt (primal algorithm). B&V suggest 10–50; on the lipschitz family μ = 10
// takes the fewest Newton steps of these.
constexpr double kMu = 10.0;
// Unboundedness: cᵀx below −kUnbounded(1 + ‖c‖), or ‖x‖∞ above kDiverged.
constexpr double kUnbounded = 1e12;
constexpr double kDiverged = 1e15;
// A step moves no variable by more than kMaxMove·(1 + ‖x‖∞). It only binds where the Newton
// matrix is singular (a line in the domain, e.g. the phase-1 direction λ = s of a block
// λI − A − sI), whose regularised direction has an arbitrary, huge length; any well-posed step
// is far shorter (it would still let a variable grow 1000-fold per step).
constexpr double kMaxMove = 1e3;
// Primal–dual step collapse: when the affine direction can go less than kCollapse of the way to
// the boundary, it is recomputed from the factor of B + δI, δ = kDamping·max_j B_jj (the proximal
// or primal regularisation of Altman & Gondzio 1999), and kept if it goes further. Why: near the
// optimum B has eigenvalues from ~1/μ (active blocks) down to ~μ/κ_P² (the flat face of the
// optimum along P, with the gains following it, seen only by the far bound P ⪯ κ_P I); rounding
// of the right-hand side along those directions is amplified by 1/curvature, and the steps
// collapse at a constant gap.
// δ = 1e-14·max B_jj is ~45 u·max B_jj: directions with curvature below it are numerically null
// in the assembled B. Damping every iteration would leave a residual δ·dx spread over all
// variables, which moves the objective beyond what the gap estimate says, so it is only the
// fallback, and the stopping rule does not take its residual branch right after a damped step
// (follow_path_pd). Only near the end of the path, gap <= sqrt(tolerance)·max(1, |cᵀx|), where
// the rounding floor is: a collapse far from it is another matter, where damped directions leave
// a dual residual far above the tolerance in the gains near κ_W (hence also the residual check
// where the direction is chosen). When the damped direction is not kept, the plain direction and
// a fresh factor of B are used.
constexpr double kCollapse = 0.05;
constexpr double kDamping = 1e-14;

// The residual term counts one variable at full weight, a pessimistic estimate of
// rᵀ(x − x*): it may exceed the tolerance by this factor — well below the false optima it
// guards against, above where real problems stall.
constexpr double kResidualSlack = 100.0;

}  // namespace tsobs::synth::barrier
