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
// Outer update t ← μt (primal algorithm). B&V suggest 10–50; on the lipschitz family μ = 10 took
// fewer Newton steps than 20 (111 / 383 against 132 / 506 at r = 16 / 64) and far fewer than 50.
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
// of the right-hand side along those directions is amplified by 1/curvature. Measured on the
// synthetic r = 1024 row: |dx|∞ jumped from 0.14 to 504 at a gap of 3e-6 (max_j B_jj 1.7e9), the
// step fell to 3e-4 even for the centring direction, and 13 iterations passed at a constant gap;
// with the damped direction there the steps were 0.53/0.49 and the run took 30 iterations
// instead of 45 (61 before the complementarity rule of follow_path_pd; 31 with the safeguards
// below).
// δ = 1e-14·max B_jj is ~45 u·max B_jj: directions with curvature below it are numerically null
// in the assembled B. Damping every iteration instead moved the objective by 2.9e-6 relative at
// r = 2048 (residual δ·dx spread over all 24598 variables) while the gap estimate said 9e-8,
// so it is only the fallback, and the stopping rule does not take its residual branch right
// after a damped step (follow_path_pd). 0.05 (against 0.01: 36 iterations at r = 1024). Only
// near the end of the path, gap <= sqrt(tolerance)·max(1, |cᵀx|), where the rounding floor is:
// a collapse far from it is another matter — on the unit-test lipschitz family (κ_W = 1e4)
// r = 256 collapsed at iteration 14, gap 4e-3, and with the damped direction there the run
// stalled at a gap estimate of 2.3e-6 after 56 iterations instead of converging in 43 (with the
// late-path condition alone it still stalled there, its late damped directions leaving a dual
// residual 1500 times the tolerance in the gains near κ_W: hence the residual check where the
// direction is chosen). Of the benchmark rows only r = 1024 and 4096 reach it. When the damped
// direction is not kept, the plain direction and a fresh factor of B are used.
constexpr double kCollapse = 0.05;
constexpr double kDamping = 1e-14;

// The residual term counts one variable at full weight, a pessimistic estimate of
// rᵀ(x − x*): it may exceed the tolerance by this factor (measured with the earlier
// ‖r‖∞·‖x‖∞ term: the false optimum it guards against was 1e5 above it, the problem-set
// lipschitz problem stalled 30 above).
constexpr double kResidualSlack = 100.0;

}  // namespace tsobs::synth::barrier
