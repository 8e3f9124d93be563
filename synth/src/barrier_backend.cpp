// Structured log-barrier backend "barrier" (DESIGN.md §4): interior-point path following on the
// LMI problem of lmi.hpp, with the Newton matrix assembled sparse and factorised by CHOLMOD.
// Two algorithms share the structured machinery (SolverSettings::algorithm):
//
// "primal" — the primal log-barrier method of Boyd & Vandenberghe 2004, ch. 11. Follows the
// central path of
//   f_t(x) = t cᵀx − Σ_k log det Z_k(x) − Σ_j [log(x_j − l_j) + log(u_j − x_j)],
//   Z_k(x) = −M_k(x) − εI,
// for t ← μt (μ = 10), each centring by damped Newton with a backtracking line search that
// keeps every Z_k positive definite (its Cholesky succeeds) and every finite bound strict.
// Stopping rule: after centring at t, (Z_k⁻¹/t) is dual feasible and cᵀx − p* <= m/t with
// m = Σ_k size(Z_k) + number of finite bounds (the barrier parameter; B&V §11.2.2); stop when
//   m/t <= tolerance · max(1, |cᵀx|).
// A centring ends when the Newton decrement satisfies λ²/2 <= 1e-10 (or λ² stops shrinking
// below 1e-5, the rounding floor at large t: quadratic convergence would have divided it).
//
// "primal-dual" (the default) — the same Newton matrix with the dual iterate X_k in place of
// Z_k⁻¹/t: B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹), the HKM direction with Mehrotra's
// predictor–corrector (Helmberg–Rendl–Vanderbei–Wolkowicz 1996, Kojima–Shindoh–Hara 1997,
// Monteiro 1997; what SDPA does), x kept strictly feasible. B is formed as a Gram matrix of
// H_i = L⁻¹ F_i R (Z = L Lᵀ, X = R Rᵀ) and X dZ Z⁻¹ of the direction from the same factors, so
// that near the optimum, where Z⁻¹ ~ 1/μ, B dx = rhs still means dual feasibility of the step
// up to rounding relative to those factors (gram_kernel; the first iteration of a phase, which
// reuses the barrier Hessian, is the exception, harmless at the starting μ0; so is a damped
// direction, kCollapse, which solves B dx = rhs only approximately). Stopping rule: the gap
// Σ_k tr(X_k Z_k) + Σ w·slack <= tolerance·max(1, |cᵀx|) — or below the effect of the dual
// residual, once that has stopped falling — with the dual residual
// r = c + Σ_k tr(F_k· X_k) − w_l + w_u small enough that its effect, estimated as
// max_j |r_j|·max(1, |x_j|), is below 100·tolerance·max(1, |cᵀx|) (details at follow_path_pd). A stall
// close to that returns the best point as Feasible with its gap bound; a stall far from it
// restarts with the primal method. Where the affine step collapses (< kCollapse of the way to the
// boundary), the direction is recomputed from a damped factor of the Newton matrix (kDamping).
// Why it is the default: on the lipschitz max-beta family (n = 6, p = 2) the primal method's
// Newton steps grow with the rule count — its central path crawls as the gains approach their
// bound κ_W (111 / 383 steps at r = 16 / 64, ~440 at r = 256 even with μ = 3–5) — while the
// primal–dual one takes 18 / 22 / 29 / 29 / 45 / 54 iterations at r = 16 / 64 / 256 / 512 /
// 2048 / 4096 (benchmark of 5a18561, synthetic family, κ_W = 10) for the same optimum, each
// iteration costing about one structured assembly; r = 1024 took 61 there, on a rounding floor
// of the dual residual (u·|B|·|dx| summed over the rules in the rows of P, with B ~ 1/μ on the
// active blocks and dx large along the flat optimal face of P), 31 with the complementarity rule
// and the damped direction (kCollapse), and r = 2048 / 4096 42 / 45.
// The primal method stays available ("primal"): its m/t needs no dual residual, and it is the
// fallback when the primal–dual run fails far from the tolerance.
//
// Phase 1 (B&V §11.4.1), with the chosen algorithm, finds a strictly feasible start: minimise s
// subject to M_k(x) − sI ⪯ −εI, from x0 (settings.x0 or 0, pushed inside the bounds) and
// s0 = max_k λ_max(M_k(x0)) + ε + max(1, 0.1|·|). It stops as soon as x is strictly feasible
// with a margin relative to s: s < 0, or Z_k(x) ≻ s·I for every block (feasible_without_s). Its
// optimum obeys
// s* >= s − gap (m₁/t for primal; for primal–dual the gap Σ tr(X'Z) of an exactly dual-feasible
// correction X' of X, Barrier::certified_gap — its gap estimate only decides when to compute it);
// when that lower bound is > 0, or phase 1 has converged with s >= 0, no point has
// margin ε: Infeasible, with s* in the message, and worst_lambda_max (>= s* − ε) at the
// returned least-infeasible x.
//
// Structure. Block k touches a subset of v_k variables (P touches every rule block, W_i only
// the blocks of rule i): its Newton-matrix contribution is a dense v_k × v_k matrix on that
// subset, and the Newton matrix is the sparse union of these (an arrowhead: the shared P, γ are
// a dense border, the per-rule W_i diagonal blocks). The pattern is fixed, so CHOLMOD analyses
// it once per phase and factorises numerically at each Newton step; where there is such a dense
// border, CHOLMOD factorises the rest and the border is eliminated by its small dense Schur
// complement (CholmodSystem, "The dense border"). A block's contribution
// costs O(v_k·nnz(F)·n_k) to form G_kj = Z_k⁻¹ F_kj (and X_k F_kj) and 2 v_k² n_k² for
// [tr(G_ki G_kj)] (one GEMM) — never the O(v_k² n_k³) of forming Z⁻¹F_iZ⁻¹ — so the cost of a
// Newton step is linear in the number of rules.
//
// Unboundedness: cᵀx below −1e12(1 + ‖c‖) or ‖x‖∞ above 1e15 along the iterates → Unbounded;
// a variable no block sees, with c pushing it to an infinite bound, is reported up front.
// Bilinear terms (the α·P of max-alpha) make the problem non-convex: the backend returns
// NumericalError with the message "barrier backend: affine problems only; use ipopt for
// max-alpha" rather than throwing, because the problem itself is valid input — it is the call
// that cannot be served (STYLE.md: outcome of the call ≠ bad input).
// iterations = Newton steps (primal) or primal–dual iterations, phase 1 included.

#include "tsobs/synth/barrier.hpp"

#include "backends.hpp"

#include <cholmod.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <new>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace tsobs::synth {
namespace {

using Clock = std::chrono::steady_clock;

/// raw_status of the barrier backend.
enum class BarrierCode : int {
  Converged = 0,            ///< gap bound below tolerance
  PhaseOneInfeasible = 1,   ///< phase-1 lower bound s* > 0
  NoStrictInterior = 2,     ///< phase 1 converged with s* >= 0 (within tolerance of 0)
  Unbounded = 3,            ///< cᵀx below −1e12(1 + ‖c‖) or a variable diverges
  IterationLimit = 4,
  TimeLimit = 5,
  Stalled = 6,              ///< the line search found no decrease (rounding at large t)
  FactorizationFailed = 7,  ///< Newton matrix not positive definite even when regularised
  BilinearUnsupported = 8,
  TrivialProblem = 9,       ///< no free variable: only a feasibility check was made
};

const char* code_name(BarrierCode c) {
  switch (c) {
    case BarrierCode::Converged: return "converged";
    case BarrierCode::PhaseOneInfeasible: return "phase1_infeasible";
    case BarrierCode::NoStrictInterior: return "no_strict_interior";
    case BarrierCode::Unbounded: return "unbounded";
    case BarrierCode::IterationLimit: return "iteration_limit";
    case BarrierCode::TimeLimit: return "time_limit";
    case BarrierCode::Stalled: return "line_search_stalled";
    case BarrierCode::FactorizationFailed: return "factorization_failed";
    case BarrierCode::BilinearUnsupported: return "bilinear_unsupported";
    case BarrierCode::TrivialProblem: return "no_free_variables";
  }
  return "unknown";
}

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

struct Entry {
  int row;
  int col;
  double value;
};

/// The entries of a block's coefficient matrices, one list per local variable, stored in one
/// contiguous array per block: every pass over the blocks (dual residual, directions, Newton
/// matrix, update) reads all lists of a block in turn, and with one heap vector per list those
/// reads were scattered over the heap.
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

/// F (lower entries, symmetric) as Σ_s (e_s g_sᵀ + g_s e_sᵀ) over a greedy cover of its entries
/// (every entry (r, c) has r or c among the s; a diagonal entry v at (s, s) is v/2 in g_s), or
/// empty when 3·(terms) >= n: then H = L⁻¹ F R costs fewer operations as a dense product (n³)
/// than as the terms' 3n² each. The coefficients of P in a lipschitz rule block have 2 terms and
/// those of W one (F_W = −(e_a c_bᵀ + c_b e_aᵀ)), γ's identity block needs n/2: dense.
/// `count`, `term_of` (both of size >= n; term_of all −1, and left so on return) and `covered`
/// are scratch that the caller keeps across calls (build_internal: one call per variable and
/// block).
std::vector<CoverTerm> low_rank_form(std::span<const Entry> F, int n, std::vector<int>& count,
                                     std::vector<int>& term_of, std::vector<char>& covered) {
  std::vector<CoverTerm> out;
  covered.assign(F.size(), 0);
  std::size_t left = F.size();
  while (left > 0) {
    std::fill(count.begin(), count.begin() + n, 0);
    for (std::size_t e = 0; e < F.size(); ++e) {
      if (covered[e]) continue;
      ++count[F[e].row];
      if (F[e].col != F[e].row) ++count[F[e].col];
    }
    const int s = static_cast<int>(std::max_element(count.begin(), count.begin() + n) - count.begin());
    out.push_back({s, {}});
    if (3 * static_cast<int>(out.size()) >= n) return {};
    for (std::size_t e = 0; e < F.size(); ++e)
      if (!covered[e] && (F[e].row == s || F[e].col == s)) {
        covered[e] = 1;
        --left;
      }
  }
  for (std::size_t t = 0; t < out.size(); ++t) term_of[out[t].s] = static_cast<int>(t);
  for (const Entry& e : F) {
    if (e.row == e.col) {
      out[term_of[e.row]].g.push_back({e.row, 0.5 * e.value});
    } else if (term_of[e.row] >= 0) {
      out[term_of[e.row]].g.push_back({e.col, e.value});
    } else {
      out[term_of[e.col]].g.push_back({e.row, e.value});
    }
  }
  for (const CoverTerm& t : out) term_of[t.s] = -1;
  return out;
}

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

/// Builds the internal problem: `to_internal[j]` is the internal index of original variable j or
/// −1 (then its value x_full(j) is folded into the constant). `with_s` appends the phase-1
/// variable s (M_k − sI, i.e. Z_k + sI) as the last internal variable.
IProblem build_internal(const Problem& pb, const std::vector<int>& to_internal, const Vec& x_full,
                        bool with_s, const Vec& c_internal) {
  IProblem ip;
  ip.nv = 0;
  for (int v : to_internal) ip.nv = std::max(ip.nv, v + 1);
  const int s_var = with_s ? ip.nv : -1;
  if (with_s) ++ip.nv;
  ip.c = c_internal;
  ip.lower = Vec::Constant(ip.nv, -kInf);
  ip.upper = Vec::Constant(ip.nv, kInf);
  ip.original.assign(ip.nv, -1);
  for (int j = 0; j < pb.num_vars(); ++j) {
    const int v = to_internal[j];
    if (v < 0) continue;
    ip.lower(v) = pb.vars[j].lower;
    ip.upper(v) = pb.vars[j].upper;
    ip.original[v] = j;
  }
  std::vector<int> local(ip.nv, -1);
  std::vector<int> count, term_of;  // low_rank_form scratch
  std::vector<char> covered;
  for (std::size_t k = 0; k < pb.blocks.size(); ++k) {
    const Block& b = pb.blocks[k];
    IBlock ib;
    ib.size = b.size;
    ib.original = static_cast<int>(k);
    ib.Z0 = Mat::Zero(b.size, b.size);
    ib.Z0.diagonal().setConstant(-pb.epsilon);
    for (const Coef& cf : b.coefs) {
      const int v = cf.var < 0 ? -1 : to_internal[cf.var];
      if (v >= 0) ib.vars.push_back(v);
    }
    if (with_s) ib.vars.push_back(s_var);
    std::sort(ib.vars.begin(), ib.vars.end());
    ib.vars.erase(std::unique(ib.vars.begin(), ib.vars.end()), ib.vars.end());
    for (std::size_t a = 0; a < ib.vars.size(); ++a) local[ib.vars[a]] = static_cast<int>(a);
    std::vector<std::vector<Entry>> lists(ib.vars.size());
    for (const Coef& cf : b.coefs) {
      const int v = cf.var < 0 ? -1 : to_internal[cf.var];
      if (v >= 0) {
        lists[local[v]].push_back({cf.row, cf.col, cf.value});
      } else {
        const double xv = cf.var < 0 ? 1.0 : x_full(cf.var);
        ib.Z0(cf.row, cf.col) -= xv * cf.value;
      }
    }
    if (with_s)
      for (int i = 0; i < b.size; ++i) lists[local[s_var]].push_back({i, i, -1.0});
    ib.F = EntryLists(lists);
    ib.cover.resize(ib.F.size());
    if (static_cast<int>(term_of.size()) < b.size) {
      count.resize(b.size);
      term_of.resize(b.size, -1);
    }
    for (std::size_t a = 0; a < ib.F.size(); ++a) ib.cover[a] = low_rank_form(ib.F[a], b.size, count, term_of, covered);
    for (int v : ib.vars) local[v] = -1;
    if (!ib.vars.empty()) {
      ip.barrier_parameter += b.size;
      ip.blocks.push_back(std::move(ib));
    }
  }
  for (int v = 0; v < ip.nv; ++v)
    ip.barrier_parameter += (std::isfinite(ip.lower(v)) ? 1 : 0) + (std::isfinite(ip.upper(v)) ? 1 : 0);
  return ip;
}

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
std::vector<const std::vector<int>*> block_var_sets(const IProblem& ip) {
  std::vector<const std::vector<int>*> sets;
  sets.reserve(ip.blocks.size());
  for (const IBlock& b : ip.blocks) sets.push_back(&b.vars);
  return sets;
}

/// The sparse symmetric Newton matrix (fixed pattern) and its CHOLMOD factor: analysed once,
/// factorised numerically per Newton step (with a dense border: the factor of the rest and the
/// border's Schur complement, see "The dense border" below).
/// Storage: the matrix permuted by CHOLMOD's fill-reducing order P (chosen once, on the
/// pattern; with a border, the order of the rest followed by the border), upper triangle,
/// analysed in natural order. cholmod_factorize then reads it as it is;
/// with the lower triangle in original order it transposes and permutes it on every
/// factorisation (cholmod_ptranspose: 4 % of the FJRM solve). position(), solve() and
/// multiply() take original indices.
class CholmodSystem {
 public:
  /// rows_of_col[j]: the rows i >= j of column j of the lower triangle, ascending.
  CholmodSystem(int n, const std::vector<std::vector<int>>& rows_of_col) : n_(n) {
    cholmod_start(&cm_);
    cm_.print = 0;  // failures are reported through our status, not printed
    try {
      const std::vector<int> border = dense_border(rows_of_col);
      nb_ = static_cast<int>(border.size());
      ns_ = n - nb_;
      const std::vector<int> perm = nb_ == 0 ? fill_reducing_order(rows_of_col, n) : order_with_border_last(rows_of_col, border);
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
      if (nb_ == 0) {
        L_ = cholmod_analyze(A_, &cm_);
        if (L_ == nullptr) throw std::runtime_error("barrier backend: CHOLMOD symbolic analysis failed");
      } else {
        // The leading ns columns of the permuted upper triangle hold only rows < ns: they are
        // the sparse part, read in place (a header over A_'s arrays, never freed as a matrix).
        As_ = *A_;
        As_.nrow = As_.ncol = static_cast<std::size_t>(ns_);
        As_.nzmax = static_cast<std::size_t>(static_cast<const int*>(A_->p)[ns_]);
        L_ = cholmod_analyze(&As_, &cm_);
        if (L_ == nullptr) throw std::runtime_error("barrier backend: CHOLMOD symbolic analysis failed");
        // Zeroed once: factorize_border writes the same (pattern) entries every time.
        Bd_ = cholmod_zeros(ns_, nb_, CHOLMOD_REAL, &cm_);
        if (Bd_ == nullptr) throw std::bad_alloc();
      }
    } catch (...) {
      cholmod_free_dense(&Bd_, &cm_);
      cholmod_free_factor(&L_, &cm_);
      cholmod_free_sparse(&A_, &cm_);
      cholmod_finish(&cm_);
      throw;
    }
  }
  CholmodSystem(const CholmodSystem&) = delete;
  CholmodSystem& operator=(const CholmodSystem&) = delete;
  ~CholmodSystem() {
    for (cholmod_dense** d : {&B_, &P_, &X_, &Y_, &E_, &Bd_, &Yd_, &Ybw_, &Ebw_}) cholmod_free_dense(d, &cm_);
    cholmod_free_factor(&L_, &cm_);
    cholmod_free_sparse(&A_, &cm_);
    cholmod_finish(&cm_);
  }

  double* values() { return static_cast<double*>(A_->x); }
  std::size_t nnz() const { return static_cast<const int*>(A_->p)[n_]; }
  /// Position of (row, col) (original indices, row >= col) in values(); −1 if not in the pattern.
  int position(int row, int col) const {
    const int r = std::min(pinv_[row], pinv_[col]);
    const int c = std::max(pinv_[row], pinv_[col]);
    const int* Ap = static_cast<const int*>(A_->p);
    const int* Ai = static_cast<const int*>(A_->i);
    const int* first = Ai + Ap[c];
    const int* last = Ai + Ap[c + 1];
    const int* it = std::lower_bound(first, last, r);
    return (it != last && *it == r) ? static_cast<int>(it - Ai) : -1;
  }
  /// position(vars[a], vars[q]) for every pair q <= a of every variable set, in the order
  /// a = 0, 1, …, q = 0 … a (index a(a+1)/2 + q), found column by column of the stored matrix: a
  /// column's rows are scattered into a dense map once, and every pair whose larger permuted
  /// index is that column is read from it — O(nnz + Σ v²), no search. (As one binary search per
  /// pair, the Barrier constructor's lookups took about 4 % of the FJRM solve.)
  std::vector<std::vector<int>> pair_positions(const std::vector<const std::vector<int>*>& sets) const {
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
  /// Numeric factorisation; false when the matrix is not (numerically) positive definite.
  /// CHOLMOD's simplicial factor is LDLᵀ: like it, this fails only on a zero pivot (a rounding-
  /// level negative pivot of the semidefinite Newton matrix is kept, not regularised).
  bool factorize() {
    const int ok = cholmod_factorize(nb_ == 0 ? A_ : &As_, L_, &cm_);
    if (ok == 0 || cm_.status != CHOLMOD_OK || L_->minor != L_->n) return false;
    return nb_ == 0 || factorize_border();
  }
  /// Solves A x = b with the factor, plus iterative refinement against the assembled A: near the
  /// optimum A is ill-conditioned and the refinement is what keeps the primal–dual residual
  /// c + Σ tr(F (X + ΔX)) (= A·dx − rhs after a full step) at rounding level.
  Vec solve(const Vec& b) {
    Vec x = raw_solve(b);
    for (int it = 0; it < kRefinements && x.allFinite(); ++it) {
      const Vec r = b - multiply(x);
      if (!(r.lpNorm<Eigen::Infinity>() > 0.0)) break;
      const Vec dx = raw_solve(r);
      if (!dx.allFinite()) break;
      x += dx;
    }
    return x;
  }
  /// The factor's solve without refinement (tests: solve_pd_system).
  Vec unrefined_solve(const Vec& b) { return raw_solve(b); }
  /// Variables eliminated by the border's Schur complement (0: one CHOLMOD factor of the whole).
  int border_size() const { return nb_; }
  /// A·x with the symmetric A stored as its upper triangle.
  Vec multiply(const Vec& x) {
    ensure_dense();
    permute_in(x, B_);
    double one[2] = {1.0, 0.0}, zero[2] = {0.0, 0.0};
    cholmod_sdmult(A_, 0, one, zero, B_, P_, &cm_);
    Vec y(n_);
    permute_out(P_, y);
    return y;
  }

 private:
  static constexpr int kRefinements = 2;

  /// cholmod_solve2 with workspaces kept across calls (B_, X_, Y_, E_): no allocation per solve.
  Vec raw_solve(const Vec& b) {
    ensure_dense();
    permute_in(b, B_);
    Vec x(n_);
    if (nb_ > 0) {
      raw_solve_border(x);
      return x;
    }
    if (!cholmod_solve2(CHOLMOD_A, L_, B_, nullptr, &X_, nullptr, &Y_, &E_, &cm_) || X_ == nullptr) {
      x.setConstant(std::numeric_limits<double>::quiet_NaN());
    } else {
      permute_out(X_, x);
    }
    return x;
  }

  // ---- The dense border (arrowhead) ----
  // A few variables (P and γ in the observer problems, and phase 1's s) share a block with nearly
  // every other variable: the Newton matrix is an arrowhead [A_s B; Bᵀ E] with a sparse (in the
  // observer problems block-diagonal: W_i meets only W_i) A_s and nb dense border columns.
  // Factorised as a whole, CHOLMOD's simplicial (up-looking) factorisation computes each border
  // row of L by a sparse triangular solve that reads all of L's columns: nb passes over the whole
  // factor per factorisation, through memory once L outgrows the cache (at r = 2048 of the
  // synthetic family CHOLMOD took 27 % of the solve and twice the time per rule and iteration of
  // r = 64). So CHOLMOD factorises A_s alone and the border is eliminated by its Schur complement:
  //   Y = A_s⁻¹ B (one CHOLMOD solve with nb right-hand sides), S = E − Bᵀ Y (dense nb × nb,
  //   Eigen's LDLᵀ with symmetric pivoting), and A x = b is solved by u = A_s⁻¹ b_s,
  //   x_b = S⁻¹ (b_b − Bᵀ u), x_s = u − Y x_b.
  // Mathematically the factor of the whole matrix in the same order (border last); the sums are
  // formed in another order, and solve() refines against the assembled matrix either way.
  // Measured in the solve harness (minimum of repeated solves, same machine, same session):
  //   FJRM paper16 0.0141 → 0.0130 s, synthetic r = 16 / 64 / 256: 0.0121 → 0.0109,
  //   0.0553 → 0.0508, 0.313 → 0.272 s, same iterations and objectives to the printed digits;
  //   r = 2048: 5.06 → 4.10 s (42 iterations both). At r = 1024 and 4096 the last iterations,
  //   where the Newton matrix is ill-conditioned beyond 1/u (see kCollapse), take other steps:
  //   31 → 38 and 45 → 49 iterations, 1.61 → 1.61 s and 11.9 → 10.6 s.
  // Not used when the border is more than a quarter of the variables (fjrm z2, the reduced
  // formulation: there the whole matrix is nearly dense and small).

  /// A border variable shares a block with at least this fraction of all variables.
  static constexpr double kBorderDensity = 0.5;
  /// At most this many border variables (S is dense).
  static constexpr int kBorderMax = 64;

  /// The dense border variables (ascending), or none when there is no such (small) border.
  std::vector<int> dense_border(const std::vector<std::vector<int>>& lower) const {
    std::vector<int> degree(n_, 0);
    for (int j = 0; j < n_; ++j)
      for (int i : lower[j]) {
        ++degree[j];
        if (i != j) ++degree[i];
      }
    std::vector<int> border;
    for (int j = 0; j < n_; ++j)
      if (degree[j] >= kBorderDensity * n_) border.push_back(j);
    if (static_cast<int>(border.size()) > kBorderMax || 4 * static_cast<int>(border.size()) > n_) return {};
    return border;
  }

  /// CHOLMOD's fill-reducing order of the variables outside the border, then the border.
  std::vector<int> order_with_border_last(const std::vector<std::vector<int>>& lower, const std::vector<int>& border) {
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

  /// After A_s is factorised: Y = A_s⁻¹ B and the factor of S = E − Bᵀ Y.
  bool factorize_border() {
    const int* Ap = static_cast<const int*>(A_->p);
    const int* Ai = static_cast<const int*>(A_->i);
    const double* Ax = static_cast<const double*>(A_->x);
    double* bd = static_cast<double*>(Bd_->x);  // zero outside the pattern (constructor)
    Mat S = Mat::Zero(nb_, nb_);
    for (int j = 0; j < nb_; ++j)
      for (int p = Ap[ns_ + j]; p < Ap[ns_ + j + 1]; ++p) {
        const int i = Ai[p];
        if (i < ns_)
          bd[static_cast<std::size_t>(j) * ns_ + i] = Ax[p];
        else
          S(i - ns_, j) = S(j, i - ns_) = Ax[p];  // upper triangle: i − ns <= j
      }
    if (!cholmod_solve2(CHOLMOD_A, L_, Bd_, nullptr, &Yd_, nullptr, &Ybw_, &Ebw_, &cm_) || Yd_ == nullptr) return false;
    const Eigen::Map<const Mat> B(bd, ns_, nb_);
    const Eigen::Map<const Mat> Y(static_cast<const double*>(Yd_->x), ns_, nb_);
    S.noalias() -= B.transpose() * Y;
    border_ldlt_.compute(S);  // reads the lower triangle
    if (border_ldlt_.info() != Eigen::Success) return false;
    for (int j = 0; j < nb_; ++j)
      if (border_ldlt_.vectorD()(j) == 0.0) return false;  // a zero pivot, as CHOLMOD reports it
    return true;
  }

  /// x = A⁻¹ b by the border elimination; b permuted in B_.
  void raw_solve_border(Vec& x) {
    const double* b = static_cast<const double*>(B_->x);
    cholmod_dense bs = *B_;  // b_s: the leading ns entries of B_
    bs.nrow = bs.nzmax = bs.d = static_cast<std::size_t>(ns_);
    if (!cholmod_solve2(CHOLMOD_A, L_, &bs, nullptr, &X_, nullptr, &Y_, &E_, &cm_) || X_ == nullptr) {
      x.setConstant(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    Eigen::Map<Vec> u(static_cast<double*>(X_->x), ns_);
    const Eigen::Map<const Mat> B(static_cast<const double*>(Bd_->x), ns_, nb_);
    const Eigen::Map<const Mat> Y(static_cast<const double*>(Yd_->x), ns_, nb_);
    Vec rb = Eigen::Map<const Vec>(b + ns_, nb_);
    rb.noalias() -= B.transpose() * u;
    const Vec xb = border_ldlt_.solve(rb);
    u.noalias() -= Y * xb;
    for (int i = 0; i < n_; ++i) {
      const int k = pinv_[i];
      x(i) = k < ns_ ? u(k) : xb(k - ns_);
    }
  }

  /// to(P(i)) = from(i) and back.
  void permute_in(const Vec& from, cholmod_dense* to) const {
    double* t = static_cast<double*>(to->x);
    for (int i = 0; i < n_; ++i) t[pinv_[i]] = from(i);
  }
  void permute_out(const cholmod_dense* from, Vec& to) const {
    const double* f = static_cast<const double*>(from->x);
    for (int i = 0; i < n_; ++i) to(i) = f[pinv_[i]];
  }

  /// A pattern matrix (values 0) with columns cols (ascending rows), symmetric storage stype.
  cholmod_sparse* pattern_matrix(const std::vector<std::vector<int>>& cols, std::size_t nnz, int stype) {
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

  /// CHOLMOD's fill-reducing order (its default choice among its methods) of the pattern of
  /// size n.
  std::vector<int> fill_reducing_order(const std::vector<std::vector<int>>& lower, int n) {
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

  void ensure_dense() {
    if (B_ == nullptr) B_ = cholmod_allocate_dense(n_, 1, n_, CHOLMOD_REAL, &cm_);
    if (P_ == nullptr) P_ = cholmod_allocate_dense(n_, 1, n_, CHOLMOD_REAL, &cm_);
    if (B_ == nullptr || P_ == nullptr) throw std::bad_alloc();
  }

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
  // The dense border (nb_ > 0; L_ is then the factor of the sparse part A_s alone).
  int nb_ = 0;                  ///< border variables (the last nb_ permuted indices)
  int ns_ = 0;                  ///< n − nb
  cholmod_sparse As_{};         ///< A_s: a header over A_'s leading ns columns
  cholmod_dense* Bd_ = nullptr; ///< B, dense ns × nb
  cholmod_dense* Yd_ = nullptr; ///< Y = A_s⁻¹ B (and CHOLMOD's workspaces for it)
  cholmod_dense* Ybw_ = nullptr;
  cholmod_dense* Ebw_ = nullptr;
  Eigen::LDLT<Mat> border_ldlt_;  ///< S = E − Bᵀ Y
};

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

/// Estimate of the residual's effect rᵀ(x − x*) on the gap: max_j |r_j|·max(1, |x_j|).
double residual_term(const Vec& r, const Vec& x) {
  return (r.cwiseAbs().array() * x.cwiseAbs().array().max(1.0)).maxCoeff();
}

enum class StepOutcome { Centered, Stepped, Stalled, Singular };

/// Workspace of the path-following method on one internal problem.
class Barrier {
 public:
  explicit Barrier(const IProblem& ip) : ip_(ip), sys_(ip.nv, hessian_pattern(ip)) {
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
    dx_ = Vec::Zero(ip.nv);
  }

  /// Sets the point; false when it is not strictly feasible.
  bool set_point(const Vec& x) {
    x_ = x;
    for (int j = 0; j < ip_.nv; ++j)
      if (!(x(j) > ip_.lower(j) && x(j) < ip_.upper(j))) return false;
    for (std::size_t k = 0; k < ip_.blocks.size(); ++k)
      if (!refresh_block(k)) return false;
    return true;
  }
  const Vec& x() const { return x_; }

  double value(double t) const {
    double f = t * ip_.c.dot(x_);
    for (const BlockWork& w : work_) f -= w.logdet;
    for (int j = 0; j < ip_.nv; ++j) {
      if (std::isfinite(ip_.lower(j))) f -= std::log(x_(j) - ip_.lower(j));
      if (std::isfinite(ip_.upper(j))) f -= std::log(ip_.upper(j) - x_(j));
    }
    return f;
  }

  /// Gradient (gradient()) and the Newton matrix (into the CHOLMOD values) at the current point.
  void derivatives(double t) {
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
  const Vec& gradient() const { return g_; }

  /// The Newton system's solver (tests: solve_pd_system).
  CholmodSystem& system() { return sys_; }
  /// Dense copy of the Newton matrix (tests).
  Mat dense_hessian() {
    Mat H = Mat::Zero(ip_.nv, ip_.nv);
    for (int col = 0; col < ip_.nv; ++col)
      for (int row = col; row < ip_.nv; ++row) {
        const int p = sys_.position(row, col);
        if (p >= 0) H(row, col) = H(col, row) = sys_.values()[p];
      }
    return H;
  }

  /// Factorises the Newton matrix, adding a growing multiple of I when it is singular (a
  /// direction the blocks do not see, e.g. an unbounded variable). False if that fails too.
  bool factorize() {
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
  Vec solve(const Vec& b) { return sys_.solve(b); }
  /// Refactorises the assembled (primal–dual) Newton matrix with δ = kDamping·max_j B_jj added to
  /// its diagonal, for the factor only: solve() still refines against the matrix as assembled
  /// (with any multiple of I an earlier factorize() had to add). Directions of B with curvature
  /// far below δ are those it cannot resolve (see kDamping); the damped factor leaves them nearly
  /// unmoved, and solve()'s two refinement steps recover the directions with curvature well above
  /// δ (one with curvature λ keeps a relative error of about (δ/(λ + δ))³). Keeps the scale of a
  /// reused barrier matrix and the regularized() flag. False when even the damped matrix cannot be
  /// factorised.
  bool damp_factor() {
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
  /// The effect of the current direction's linear-system residual e = B dx − rhs on the gap
  /// estimate, residual_term(e, x): after a full step the dual residual changes by e (B dx = rhs
  /// is dual feasibility of the step). Costs one sparse product.
  double direction_residual_term() {
    const Vec e = matrix_scale_ * sys_.multiply(dx_) - rhs_;
    return residual_term(e, x_);
  }
  /// Back from damp_factor to the factor of the matrix as assembled (same scale, same flags).
  bool undamp_factor() { return refactor(); }
  /// factorize() of the values as they are, keeping the scale of a reused barrier matrix and the
  /// regularized() flag (damp_factor, undamp_factor).
  bool refactor() {
    const double scale = matrix_scale_;
    const bool was_regularized = regularized_;
    const bool ok = factorize();
    matrix_scale_ = scale;
    regularized_ = regularized_ || was_regularized;
    return ok;
  }
  /// The direction of this iteration came from damp_factor's factor (diagnostics).
  bool damped() const { return damped_; }
  /// The last factorize() needed a multiple of I (a direction no block or bound sees).
  bool regularized() const { return regularized_; }
  /// Counts factorize() calls: tells whether the factor is still the one a caller made.
  long factor_generation() const { return factor_generation_; }

  /// One damped Newton step at parameter t.
  StepOutcome newton_step(double t, double& lambda2, double& step) {
    step = 0.0;
    derivatives(t);
    if (!factorize()) return StepOutcome::Singular;
    dx_ = -solve(g_);
    if (!dx_.allFinite()) {
      dx_.setZero();
      return StepOutcome::Singular;
    }
    lambda2 = -g_.dot(dx_);
    // λ² = gᵀH⁻¹g >= 0; a clearly negative value means the solve lost all accuracy (H too
    // ill-conditioned), which must not pass for a centred point.
    if (lambda2 < -kNewtonTol || !std::isfinite(lambda2)) {
      dx_.setZero();
      return StepOutcome::Singular;
    }
    StepOutcome out = StepOutcome::Centered;
    if (lambda2 / 2.0 > kNewtonTol) out = line_search(t, lambda2, all_vars_, all_blocks_, step);
    dx_.setZero();
    return out;
  }

  // ---- primal-dual (HKM direction, Mehrotra predictor–corrector) ----
  // Dual variables X_k ≻ 0 per block and w ≥ 0 per finite bound, with the Lagrangian
  // L = cᵀx − Σ_k tr(X_k Z_k(x)) − Σ w_l (x − l) − Σ w_u (u − x). Dual feasibility:
  // r_j = c_j + Σ_k tr(F_kj X_k) − w_l,j + w_u,j = 0; the gap cᵀx − d(X) = Σ tr(X Z) + Σ w z.

  /// Phase 1 (blocks Z_k(x) + sI, s > 0 the value of its last variable): whether x is strictly
  /// feasible without s and not next to the boundary: every Z_k(x) = (Z_k + sI) − sI ≻ s·I, so
  /// λ_min(Z_k(x)) >= λ_min(Z_k + sI)/2 — phase 2 then starts at least half as far inside as
  /// phase 1 was (a Z_k(x) ≻ 0 barely would give X = μ0 Z⁻¹ entries ~1/λ_min). One Cholesky per
  /// block, of Z_k + sI − (2s + δ)I, δ = 1e-9·max(1, max diag) for the rounding of re-forming
  /// Z_k(x) in phase 2.
  bool feasible_without_s(double s) {
    for (BlockWork& w : work_) {
      w.T = w.Z;
      const double delta = 1e-9 * std::max(1.0, w.T.diagonal().cwiseAbs().maxCoeff());
      w.T.diagonal().array() -= 2.0 * s + delta;
      trial_llt_.compute(w.T);
      if (trial_llt_.info() != Eigen::Success) return false;
    }
    return true;
  }

  /// Sets the dual blocks (internal order), w = 0 (tests: evaluate_pd_matrix).
  void set_dual(const std::vector<Mat>& X) {
    for (std::size_t k = 0; k < work_.size(); ++k) work_[k].X = X[k];
    wl_ = Vec::Zero(ip_.nv);
    wu_ = Vec::Zero(ip_.nv);
  }

  /// X = μ0·Z⁻¹, w = μ0/slack: the central-path dual point for t = 1/μ0.
  void init_dual(double mu0) {
    for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
      BlockWork& w = work_[k];
      w.S.setIdentity(ip_.blocks[k].size, ip_.blocks[k].size);
      w.llt.solveInPlace(w.S);
      w.X = mu0 * w.S;
    }
    wl_ = Vec::Zero(ip_.nv);
    wu_ = Vec::Zero(ip_.nv);
    for (int j = 0; j < ip_.nv; ++j) {
      if (std::isfinite(ip_.lower(j))) wl_(j) = mu0 / (x_(j) - ip_.lower(j));
      if (std::isfinite(ip_.upper(j))) wu_(j) = mu0 / (ip_.upper(j) - x_(j));
    }
  }

  /// Σ_k tr(X_k Z_k) + Σ w·slack (the duality gap when the dual residual is zero).
  double complementarity() const {
    double g = 0.0;
    for (const BlockWork& w : work_) g += trace_lower(w.X, w.Z);
    for (int j = 0; j < ip_.nv; ++j) {
      if (std::isfinite(ip_.lower(j))) g += wl_(j) * (x_(j) - ip_.lower(j));
      if (std::isfinite(ip_.upper(j))) g += wu_(j) * (ip_.upper(j) - x_(j));
    }
    return g;
  }

  Vec dual_residual() const {
    Vec r = ip_.c - wl_ + wu_;
    for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
      const IBlock& b = ip_.blocks[k];
      for (std::size_t a = 0; a < b.vars.size(); ++a) r(b.vars[a]) += trace_product(b.F[a], work_[k].X);
    }
    return r;
  }

  /// The per-block factors of an iteration: L⁻¹ for Z = L Lᵀ (w.llt), Z⁻¹ = L⁻ᵀ L⁻¹ from it, and
  /// the Cholesky factor R of X for the Gram kernel (w.gram false when X has lost definiteness to
  /// rounding: the product form is used for that block).
  void prepare_block(std::size_t k) {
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

  /// The first Newton matrix of a path without assembling it: right after init_dual(μ0)
  /// (X = μ0 Z⁻¹, w = μ0/slack) B is exactly μ0 times the barrier Hessian H at t = 0, and p is
  /// that barrier's gradient — both of which derivatives(0) + factorize() (initial_t) have just
  /// formed and factorised. So the factor of H is kept and pd_direction divides by μ0; this
  /// saves one assembly per phase (2 of ~23 on the FJRM row). Call only when that factorisation
  /// succeeded unregularised and nothing has been factorised since (factor_generation).
  void reuse_barrier_matrix(double mu0) {
    for (std::size_t k = 0; k < ip_.blocks.size(); ++k) prepare_block(k);
    p_ = g_;
    matrix_scale_ = mu0;
  }

  /// Assembles B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹) + Σ w/slack (sparse, same pattern as the
  /// barrier Hessian: X replaces Z⁻¹/t) and the barrier gradient p_j = Σ_k tr(Z_k⁻¹ F_kj) + bound
  /// terms; factorises B. False when it is not positive definite even regularised.
  bool pd_matrix() {
    assemble_pd_matrix();
    return factorize();
  }

  /// pd_matrix without the factorisation (tests: evaluate_pd_matrix).
  void assemble_pd_matrix() {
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

  /// Direction for the target σμ: B dx = −c − σμ p (+ h, the Mehrotra second-order term from the
  /// stored affine direction when `corrector`), then dZ = −Σ dx F, and
  /// dX = σμ Z⁻¹ − X − sym(X dZ Z⁻¹) (− sym(dX_a dZ_a Z⁻¹)), dw likewise.
  bool pd_direction(double sigma_mu, bool corrector) {
    Vec rhs = -ip_.c - sigma_mu * p_;
    if (corrector) {
      for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
        const IBlock& b = ip_.blocks[k];
        BlockWork& w = work_[k];
        // dX_a dZ_a Z⁻¹, kept in C for the dX below (computed once per iteration).
        w.T.noalias() = affine_.dX[k] * affine_.dZ[k];
        w.C.noalias() = w.T * w.S;
        for (std::size_t a = 0; a < b.vars.size(); ++a) rhs(b.vars[a]) += trace_product(b.F[a], w.C);
      }
      for (int j = 0; j < ip_.nv; ++j) {
        if (std::isfinite(ip_.lower(j))) rhs(j) -= affine_.dwl(j) * affine_.dx(j) / (x_(j) - ip_.lower(j));
        if (std::isfinite(ip_.upper(j))) rhs(j) -= affine_.dwu(j) * affine_.dx(j) / (ip_.upper(j) - x_(j));
      }
    }
    dx_ = solve(rhs);
    if (matrix_scale_ != 1.0) dx_ /= matrix_scale_;  // reuse_barrier_matrix: the factor is of B/μ0
    rhs_ = std::move(rhs);
    if (!dx_.allFinite()) return false;
    return direction_from_dx(sigma_mu, corrector);
  }

  /// dZ = −Σ dx F, dX and dw of pd_direction from the current dx_; false when one of dX and dw
  /// is not finite (each block's dX is tested while it is still in cache, not in a pass of its
  /// own).
  bool direction_from_dx(double sigma_mu, bool corrector) {
    bool finite = true;
    for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
      const IBlock& b = ip_.blocks[k];
      BlockWork& w = work_[k];
      w.dZ.setZero(b.size, b.size);
      for (std::size_t a = 0; a < b.vars.size(); ++a) {
        const double d = dx_(b.vars[a]);
        if (d == 0.0) continue;
        for (const Entry& e : b.F[a]) {
          w.dZ(e.row, e.col) -= d * e.value;
          if (e.row != e.col) w.dZ(e.col, e.row) -= d * e.value;
        }
      }
      if (w.gram) {
        // X dZ Z⁻¹ = R (L⁻¹ dZ R)ᵀ L⁻¹, from the factors B was formed with: B dx = rhs is then
        // the dual feasibility Σ tr(F dX) = −r up to rounding relative to those factors (with
        // X·dZ·Z⁻¹ formed as products the two disagreed by the u/μ of gram_kernel).
        w.T.noalias() = w.dZ * w.R;
        w.C2.noalias() = w.Li * w.T;
        w.T.noalias() = w.R * w.C2.transpose();
        w.dX.noalias() = w.T * w.Li;
      } else {
        w.T.noalias() = w.X * w.dZ;
        w.dX.noalias() = w.T * w.S;
      }
      if (corrector) w.dX += w.C;
      w.T = 0.5 * (w.dX + w.dX.transpose());  // sym(·) into T: dX must not alias its transpose
      w.dX = sigma_mu * w.S - w.X - w.T;
      finite = finite && w.dX.allFinite();
    }
    dwl_ = Vec::Zero(ip_.nv);
    dwu_ = Vec::Zero(ip_.nv);
    for (int j = 0; j < ip_.nv; ++j) {
      if (std::isfinite(ip_.lower(j))) {
        const double z = x_(j) - ip_.lower(j);
        const double dz = dx_(j);
        dwl_(j) = sigma_mu / z - wl_(j) - wl_(j) * dz / z - (corrector ? affine_.dwl(j) * affine_.dx(j) / z : 0.0);
      }
      if (std::isfinite(ip_.upper(j))) {
        const double z = ip_.upper(j) - x_(j);
        const double dz = -dx_(j);
        dwu_(j) = sigma_mu / z - wu_(j) - wu_(j) * dz / z - (corrector ? -affine_.dwu(j) * affine_.dx(j) / z : 0.0);
      }
    }
    return finite && dwl_.allFinite() && dwu_.allFinite();
  }

  /// The primal–dual iterate, to return to the best one when the run stalls.
  struct PdState {
    Vec x;
    std::vector<Mat> X;
    Vec wl, wu;
  };
  /// Copies the iterate into st, reusing st's storage (it is saved at most iterations).
  void save_pd_state(PdState& st) const {
    st.x = x_;
    st.wl = wl_;
    st.wu = wu_;
    st.X.resize(work_.size());
    for (std::size_t k = 0; k < work_.size(); ++k) st.X[k] = work_[k].X;
  }
  void pd_restore(const PdState& st) {
    x_ = st.x;
    for (std::size_t k = 0; k < work_.size(); ++k) {
      work_[k].X = st.X[k];
      refresh_block(k);
    }
    wl_ = st.wl;
    wu_ = st.wu;
  }

  /// A gap certified by an exactly dual-feasible point: the residual r of (X, w) is removed by
  /// X' = X + X D X, D = Σ_i y_i F_i (w' likewise), with y from Σ_i y_i tr(F_j X F_i X) = −r_j —
  /// the smallest correction in the X-metric, one more sparse factorisation of the same
  /// pattern. If X' ≻ 0 and w' > 0, cᵀx − p* <= Σ tr(X' Z) + Σ w'·slack (+ the rounding-level
  /// residual of X' times ‖x‖∞). +inf when the correction leaves the cone. Leaves the Newton
  /// matrix overwritten (pd_matrix reassembles it).
  double certified_gap() {
    const Vec r = dual_residual();
    double* vals = sys_.values();
    std::fill(vals, vals + sys_.nnz(), 0.0);
    for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
      const IBlock& b = ip_.blocks[k];
      BlockWork& w = work_[k];
      const int v = static_cast<int>(b.vars.size());
      pd_kernel(k, v, w.X, w.X);
      std::size_t idx = 0;
      for (int a = 0; a < v; ++a)
        for (int q = 0; q <= a; ++q) vals[w.hpos[idx++]] += h_(a, q);
    }
    for (int j = 0; j < ip_.nv; ++j) vals[diag_pos_[j]] += wl_(j) * wl_(j) + wu_(j) * wu_(j);
    if (!factorize()) return kInf;
    const Vec y = solve(-r);
    if (!y.allFinite()) return kInf;
    const std::vector<Mat> X0 = [&] {
      std::vector<Mat> v;
      for (const BlockWork& w : work_) v.push_back(w.X);
      return v;
    }();
    const Vec wl0 = wl_, wu0 = wu_;
    bool inside = true;
    for (std::size_t k = 0; k < ip_.blocks.size() && inside; ++k) {
      const IBlock& b = ip_.blocks[k];
      BlockWork& w = work_[k];
      Mat D = Mat::Zero(b.size, b.size);
      for (std::size_t a = 0; a < b.vars.size(); ++a)
        for (const Entry& e : b.F[a]) {
          D(e.row, e.col) += y(b.vars[a]) * e.value;
          if (e.row != e.col) D(e.col, e.row) += y(b.vars[a]) * e.value;
        }
      w.T.noalias() = D * w.X;
      w.C2.noalias() = w.X * w.T;  // X D X into scratch: X must not alias its own product
      w.X += w.C2;
      w.T = 0.5 * (w.X + w.X.transpose());
      w.X = w.T;
      xllt_.compute(w.X);
      inside = xllt_.info() == Eigen::Success;
    }
    for (int j = 0; j < ip_.nv && inside; ++j) {
      wl_(j) -= y(j) * wl0(j) * wl0(j);  // lower bound: F = −1, Δw = −y w²
      wu_(j) += y(j) * wu0(j) * wu0(j);  // upper bound: F = +1, Δw = +y w²
      inside = !(wl0(j) > 0.0) || wl_(j) > 0.0;
      inside = inside && (!(wu0(j) > 0.0) || wu_(j) > 0.0);
    }
    double cert = kInf;
    if (inside) {
      const Vec r2 = dual_residual();
      cert = complementarity() + residual_term(r2, x_);
    }
    for (std::size_t k = 0; k < work_.size(); ++k) work_[k].X = X0[k];
    wl_ = wl0;
    wu_ = wu0;
    return cert;
  }

  /// Centrality (diagnostics): the extreme eigenvalues of L_kᵀ X_k L_k (Z_k = L_k L_kᵀ, the
  /// eigenvalues of X_k Z_k) over all blocks, divided by μ; also the worst block.
  void centrality(double mu, double& lo, double& hi, int& worst) const {
    lo = kInf;
    hi = 0.0;
    worst = -1;
    for (std::size_t k = 0; k < work_.size(); ++k) {
      const BlockWork& w = work_[k];
      const Mat L = w.llt.matrixL();
      const Mat M = L.transpose() * w.X * L;
      Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
      const double l = es.eigenvalues().minCoeff() / mu;
      if (l < lo) {
        lo = l;
        worst = static_cast<int>(k);
      }
      hi = std::max(hi, es.eigenvalues().maxCoeff() / mu);
    }
  }

  /// Keeps the current direction as the affine (predictor) one, which the corrector reads.
  /// By exchanging storage, not copying: every caller computes a new direction next
  /// (pd_direction writes dx, dZ, dX and dw before it reads them) or puts this one back
  /// (restore_direction), so the current direction's storage needs no content in between. At
  /// r = 2048 a copy was one more pass over all blocks' dX and dZ per call, through memory.
  void store_affine() { exchange_direction(affine_); }
  /// Sets the current direction aside (keep_direction) and puts it back (restore_direction).
  void keep_direction() { exchange_direction(kept_); }
  void restore_direction() { exchange_direction(kept_); }

  /// Largest steps keeping Z ≻ 0 (primal) and X ≻ 0, w > 0 (dual), each capped at `cap` (the
  /// callers never take more than a fraction kTau of the step to the boundary, capped at 1, so
  /// they pass 1/kTau: beyond it the exact length does not matter).
  /// Why a cap: a block whose A + cap·D is positive definite (one Cholesky) cannot limit the step
  /// below cap (the α with A + αD ≻ 0 form an interval containing 0), so the eigenvalue problem
  /// of max_step is solved only for the few blocks that limit it — it took a quarter of all
  /// instructions when solved for every block.
  void max_steps(double& ap, double& ad, double cap) {
    ap = cap;
    ad = cap;
    // The bounds first: they are cheap, and every cap they lower saves block tests.
    for (int j = 0; j < ip_.nv; ++j) {
      if (std::isfinite(ip_.lower(j))) {
        if (dx_(j) < 0.0) ap = std::min(ap, (x_(j) - ip_.lower(j)) / -dx_(j));
        if (dwl_(j) < 0.0) ad = std::min(ad, wl_(j) / -dwl_(j));
      }
      if (std::isfinite(ip_.upper(j))) {
        if (dx_(j) > 0.0) ap = std::min(ap, (ip_.upper(j) - x_(j)) / dx_(j));
        if (dwu_(j) < 0.0) ad = std::min(ad, wu_(j) / -dwu_(j));
      }
    }
    // Blocks in the order of the steps they limited in the previous call, smallest first: the
    // blocks that limit a step tend to limit the next one, and once ap (ad) is down to their
    // value the others pass with one Cholesky test. On the FJRM row this cut the eigenvalue
    // problems per solve from 457 to 163 (each costs several Choleskys of the block) and the
    // solve time by 7 %; the steps are the same minimum over the blocks.
    order_by_last_step(primal_order_, primal_last_);
    for (int k : primal_order_) {
      BlockWork& w = work_[k];
      w.T = w.Z + ap * w.dZ;  // lower triangles are what LLT reads
      trial_llt_.compute(w.T);
      primal_last_[k] = kInf;
      if (trial_llt_.info() != Eigen::Success) {
        primal_last_[k] = max_step(w.llt, w.dZ);
        ap = std::min(ap, primal_last_[k]);
      }
    }
    order_by_last_step(dual_order_, dual_last_);
    for (int k : dual_order_) {
      if (!(ad > 0.0)) break;
      BlockWork& w = work_[k];
      w.T = w.X + ad * w.dX;
      trial_llt_.compute(w.T);
      dual_last_[k] = kInf;
      if (trial_llt_.info() != Eigen::Success) {
        xllt_.compute(w.X);
        dual_last_[k] = xllt_.info() != Eigen::Success ? 0.0 : max_step(xllt_, w.dX);
        ad = std::min(ad, dual_last_[k]);
      }
    }
  }

  /// Complementarity after steps (ap, ad) along the current direction.
  double complementarity_after(double ap, double ad) const {
    double g = 0.0;
    for (const BlockWork& w : work_) {
      // tr((X + ad dX)(Z + ap dZ)) expanded, without forming either sum.
      g += trace_lower(w.X, w.Z) + ad * trace_lower(w.dX, w.Z) + ap * (w.X.cwiseProduct(w.dZ)).sum() +
           ap * ad * (w.dX.cwiseProduct(w.dZ)).sum();
    }
    for (int j = 0; j < ip_.nv; ++j) {
      if (std::isfinite(ip_.lower(j))) g += (wl_(j) + ad * dwl_(j)) * (x_(j) - ip_.lower(j) + ap * dx_(j));
      if (std::isfinite(ip_.upper(j))) g += (wu_(j) + ad * dwu_(j)) * (ip_.upper(j) - x_(j) - ap * dx_(j));
    }
    return g;
  }

  /// Primal step cap of kMaxMove (see there).
  double max_primal_move() const { return max_move(all_vars_); }

  /// Takes the steps; the primal one is halved if rounding makes a Cholesky fail.
  bool pd_update(double ap, double ad) {
    const Vec x0 = x_;
    for (int attempt = 0; attempt < 20; ++attempt) {
      x_ = x0 + ap * dx_;
      bool ok = true;
      for (int j = 0; j < ip_.nv && ok; ++j) ok = x_(j) > ip_.lower(j) && x_(j) < ip_.upper(j);
      for (std::size_t k = 0; k < ip_.blocks.size() && ok; ++k) ok = refresh_block(k);
      if (ok) break;
      if (attempt == 19) {
        x_ = x0;
        for (std::size_t k = 0; k < ip_.blocks.size(); ++k) refresh_block(k);
        return false;
      }
      ap *= 0.5;
    }
    for (BlockWork& w : work_) {
      w.X += ad * w.dX;
      w.T = 0.5 * (w.X + w.X.transpose());  // (no aliasing of X with its transpose)
      w.X = w.T;
    }
    wl_ += ad * dwl_;
    wu_ += ad * dwu_;
    return true;
  }

 private:
  struct BlockWork {
    Mat Z;                ///< lower triangle
    Mat dZ;               ///< primal: lower triangle; primal–dual: full
    Eigen::LLT<Mat> llt;
    double logdet = 0.0;
    std::vector<int> hpos;
    // primal–dual only
    Mat S;                ///< Z⁻¹
    Mat X;
    Mat dX;
    Mat T;
    Mat C;                ///< corrector term dX_a dZ_a Z⁻¹ of the current iteration
    Mat C2;               ///< scratch of the Gram-form X dZ Z⁻¹
    Mat R;                ///< Cholesky factor of X (pd_matrix)
    Mat Rt;               ///< Rᵀ (its columns are R's rows, contiguous)
    Mat Li;               ///< L⁻¹ for Z = L Lᵀ (pd_matrix)
    bool gram = false;    ///< the Newton matrix was formed by gram_kernel
  };
  /// A copy of the primal–dual search direction: dx, dw_l, dw_u and each block's dX, dZ.
  struct Direction {
    Vec dx, dwl, dwu;
    std::vector<Mat> dX, dZ;
  };
  void exchange_direction(Direction& d) {
    d.dX.resize(work_.size());
    d.dZ.resize(work_.size());
    for (std::size_t k = 0; k < work_.size(); ++k) {
      d.dX[k].swap(work_[k].dX);
      d.dZ[k].swap(work_[k].dZ);
    }
    d.dx.swap(dx_);
    d.dwl.swap(dwl_);
    d.dwu.swap(dwu_);
  }

  /// Largest step along dx_ that keeps every move within kMaxMove·(1 + ‖x‖∞).
  double max_move(const std::vector<int>& vars) const {
    double xmax = 0.0, dmax = 0.0;
    for (int j : vars) {
      xmax = std::max(xmax, std::abs(x_(j)));
      dmax = std::max(dmax, std::abs(dx_(j)));
    }
    return dmax > 0.0 ? kMaxMove * (1.0 + xmax) / dmax : kInf;
  }

  /// tr(A Z) for symmetric A (full) and symmetric Z given by its lower triangle.
  static double trace_lower(const Mat& A, const Mat& Zlower) {
    const Eigen::Index n = A.rows();
    double d = 0.0, off = 0.0;
    for (Eigen::Index c = 0; c < n; ++c) {
      d += A(c, c) * Zlower(c, c);
      for (Eigen::Index r = c + 1; r < n; ++r) off += A(r, c) * Zlower(r, c);
    }
    return d + 2.0 * off;
  }

  /// tr(F T) for F given by its lower entries (symmetric) and any square T.
  static double trace_product(std::span<const Entry> F, const Mat& T) {
    double s = 0.0;
    for (const Entry& e : F) s += e.value * (e.row == e.col ? T(e.row, e.row) : T(e.row, e.col) + T(e.col, e.row));
    return s;
  }

  /// Largest α with A + αD ≻ 0 given A = LLᵀ: 1/max(0, −λ_min(L⁻¹ D L⁻ᵀ)).
  static double max_step(const Eigen::LLT<Mat>& llt, const Mat& D) {
    const Mat LiD = llt.matrixL().solve(D);
    const Mat LiDt = LiD.transpose();
    const Mat M = llt.matrixL().solve(LiDt);
    Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
    const double lmin = es.eigenvalues().minCoeff();
    return lmin < 0.0 ? -1.0 / lmin : kInf;
  }

  /// order = the block indices sorted by last (ascending, stable); sizes them on first use.
  void order_by_last_step(std::vector<int>& order, std::vector<double>& last) const {
    if (order.size() != ip_.blocks.size()) {
      order.resize(ip_.blocks.size());
      for (std::size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
      last.assign(ip_.blocks.size(), kInf);
    }
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return last[a] < last[b]; });
  }

  /// PD kernel of block k (all its variables): traces tr_(i) = tr(R F_i) and
  /// h_ = [tr(F_i L F_j R)] = [vec(L F_i)ᵀ vec((R F_j)ᵀ)], one GEMM as in block_kernel
  /// (L = X, R = Z⁻¹ for the Newton matrix; L = R = X for the dual correction).
  void pd_kernel(std::size_t k, int count, const Mat& left, const Mat& right) {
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


  /// Gram form of the PD kernel for the Newton matrix: with Z = L Lᵀ and X = R Rᵀ (w.Li = L⁻¹,
  /// w.R = R), tr(F_i X F_j Z⁻¹) = ⟨H_i, H_j⟩ for H_i = L⁻¹ F_i R, so h_ = HᵀH (half a GEMM)
  /// and tr_(i) = tr(F_i Z⁻¹). Why not pd_kernel's [vec(X F_i)ᵀ vec(F_j Z⁻¹)]: near the optimum
  /// Z⁻¹ has entries ~1/μ, and that product sums terms of that size to get the O(1) part of B —
  /// absolute error u/μ, the same order as B's small eigenvalues. As a Gram matrix B is formed
  /// from factors whose rounding is relative to |L⁻¹||F_i||R|, positive semidefinite up to the
  /// rounding of one product. Measured on the benchmark's lipschitz family (f8601ad → 5a18561):
  /// r = 128 / 256 / 512 / 4096 took 29 / 66 / 38 / 67 iterations with the product form and
  /// 25 / 29 / 29 / 54 with this one; r = 1024 and 2048 went from stalls ("feasible" at 69 and 82)
  /// to optimal at 61 and 45; same optima. pd_direction forms X dZ Z⁻¹ from the same factors.
  void gram_kernel(std::size_t k, int count, const BlockWork& w) {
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

  bool refresh_block(std::size_t k) {
    const IBlock& b = ip_.blocks[k];
    BlockWork& w = work_[k];
    w.Z = b.Z0;
    for (std::size_t a = 0; a < b.vars.size(); ++a) {
      const double xv = x_(b.vars[a]);
      for (const Entry& e : b.F[a]) w.Z(e.row, e.col) -= xv * e.value;
    }
    w.llt.compute(w.Z);
    if (w.llt.info() != Eigen::Success) return false;
    w.logdet = 2.0 * w.llt.matrixLLT().diagonal().array().log().sum();
    return std::isfinite(w.logdet);
  }

  void bound_terms(int j, double& g, double& h) const {
    if (std::isfinite(ip_.lower(j))) {
      const double d = 1.0 / (x_(j) - ip_.lower(j));
      g -= d;
      h += d * d;
    }
    if (std::isfinite(ip_.upper(j))) {
      const double d = 1.0 / (ip_.upper(j) - x_(j));
      g += d;
      h += d * d;
    }
  }

  /// For the block's local variables cols[0..count): traces tr_(i) = tr(S F_i) and
  /// h_ = [tr(S F_i S F_j)], from G_i = S F_i (O(nnz(F_i)·n) each) and one GEMM
  /// (2·count²·n² flops): H_ij = Σ_pq G_i(p,q) G_j(q,p) = vec(G_i)ᵀ vec(G_jᵀ).
  void block_kernel(std::size_t k, const int* cols, int count) {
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

  /// f(x + s·dx) − f(x) over the given variables and blocks (dx_ is zero elsewhere), computed
  /// from differences (log det per block, log1p for bounds) so that the large t·cᵀx does not
  /// swamp the decrease; false when infeasible.
  bool trial(double t, double s, const std::vector<int>& vars, const std::vector<int>& blocks, double& df) {
    df = 0.0;
    for (int j : vars) {
      const double step = s * dx_(j);
      df += t * ip_.c(j) * step;
      if (std::isfinite(ip_.lower(j))) {
        const double r = step / (x_(j) - ip_.lower(j));
        if (!(r > -1.0)) return false;
        df -= std::log1p(r);
      }
      if (std::isfinite(ip_.upper(j))) {
        const double r = -step / (ip_.upper(j) - x_(j));
        if (!(r > -1.0)) return false;
        df -= std::log1p(r);
      }
    }
    for (int k : blocks) {
      BlockWork& w = work_[k];
      trial_llt_.compute(w.Z + s * w.dZ);
      if (trial_llt_.info() != Eigen::Success) return false;
      const double ld = 2.0 * trial_llt_.matrixLLT().diagonal().array().log().sum();
      if (!std::isfinite(ld)) return false;
      df -= ld - w.logdet;
    }
    return std::isfinite(df);
  }

  /// Damped Newton step along dx_ (restricted to vars / blocks), then the update.
  StepOutcome line_search(double t, double lambda2, const std::vector<int>& vars,
                          const std::vector<int>& blocks, double& step) {
    const double lambda = std::sqrt(lambda2);
    // Z(x + s·dx) = Z(x) + s·dZ, dZ = −Σ dx_j F_j.
    for (int k : blocks) {
      const IBlock& b = ip_.blocks[k];
      BlockWork& w = work_[k];
      w.dZ.setZero(b.size, b.size);
      for (std::size_t a = 0; a < b.vars.size(); ++a) {
        const double d = dx_(b.vars[a]);
        if (d == 0.0) continue;
        for (const Entry& e : b.F[a]) w.dZ(e.row, e.col) -= d * e.value;
      }
    }
    double s_bound = kInf;  // largest step the finite bounds allow
    for (int j : vars) {
      if (dx_(j) < 0.0 && std::isfinite(ip_.lower(j))) s_bound = std::min(s_bound, (x_(j) - ip_.lower(j)) / -dx_(j));
      if (dx_(j) > 0.0 && std::isfinite(ip_.upper(j))) s_bound = std::min(s_bound, (ip_.upper(j) - x_(j)) / dx_(j));
    }
    double s = std::min({1.0, 0.99 * s_bound, max_move(vars)});
    const double slope = -lambda2;  // gᵀdx
    const bool armijo = lambda >= kQuadraticRegion;
    const double damped = 1.0 / (1.0 + lambda);  // always feasible and decreasing (Nesterov)
    double df = 0.0;
    for (;;) {
      if (trial(t, s, vars, blocks, df) && (!armijo || df <= kArmijo * s * slope)) break;
      if (armijo && s > damped && s * kBacktrack < damped) {
        s = damped;  // do not backtrack past the step the theory guarantees
        if (trial(t, s, vars, blocks, df) && df < 0.0) break;
      }
      s *= kBacktrack;
      if (s < kMinStep) return StepOutcome::Stalled;
    }
    for (int attempt = 0; attempt < 2; ++attempt) {
      for (int j : vars) x_(j) += s * dx_(j);
      bool ok = true;
      for (int k : blocks) ok = refresh_block(k) && ok;
      if (ok) {
        step = s;
        return StepOutcome::Stepped;
      }
      // Rounding between Z + s·dZ and Z(x + s·dx): retreat halfway and retry once.
      for (int j : vars) x_(j) -= 0.5 * s * dx_(j);
      s *= 0.5;
      ok = true;
      for (int k : blocks) ok = refresh_block(k) && ok;
      if (ok) {
        step = s;
        return StepOutcome::Stepped;
      }
      for (int j : vars) x_(j) -= s * dx_(j);
      s *= 0.5;
    }
    for (int k : blocks) refresh_block(k);
    return StepOutcome::Stalled;
  }

  const IProblem& ip_;
  CholmodSystem sys_;
  std::vector<BlockWork> work_;
  // Eigen's alignment (not malloc's 16 bytes): the kernels map these buffers as matrices, and
  // Eigen's vectorised products and reductions split their loops at the first aligned element,
  // so with malloc's alignment the rounding, and with it the iterates, depended on where the heap
  // happened to put them (measured: an unrelated change of allocations moved the gap estimate
  // of the FJRM row in its 4th digit at the end of the path).
  std::vector<double, Eigen::aligned_allocator<double>> g_buf_;
  std::vector<double, Eigen::aligned_allocator<double>> gt_buf_;
  std::vector<int> diag_pos_;
  std::vector<int> identity_cols_;
  std::vector<int> all_vars_;
  std::vector<int> all_blocks_;
  Eigen::LLT<Mat> trial_llt_;
  Mat S_;
  Vec u_, v_;                    ///< gram_kernel scratch
  std::vector<int> dense_vars_;  ///< gram_kernel: the variables without a low-rank form
  Mat h_;
  Vec tr_;
  Vec x_;
  Vec g_;
  Vec dx_;  ///< current direction
  Vec rhs_;  ///< the right-hand side dx_ solved for (direction_residual_term)
  bool regularized_ = false;
  bool damped_ = false;
  long factor_generation_ = 0;
  double matrix_scale_ = 1.0;  ///< the factorised matrix is B / matrix_scale_ (reuse_barrier_matrix)
  Vec p_;
  Vec wl_, wu_, dwl_, dwu_;
  Direction affine_;  ///< store_affine: the predictor direction of this iteration
  Direction kept_;    ///< keep_direction
  Eigen::LLT<Mat> xllt_;
  std::vector<int> primal_order_, dual_order_;   ///< max_steps: block order
  std::vector<double> primal_last_, dual_last_;  ///< max_steps: last step limit per block
};

/// Dense M_k(x) (affine part; bilinear terms are rejected before this is used).
Mat block_matrix(const Block& b, const Vec& x) {
  Mat M = Mat::Zero(b.size, b.size);
  for (const Coef& cf : b.coefs) {
    const double v = cf.value * (cf.var < 0 ? 1.0 : x(cf.var));
    M(cf.row, cf.col) += v;
    if (cf.row != cf.col) M(cf.col, cf.row) += v;
  }
  return M;
}

double worst_lambda_max(const Problem& pb, const Vec& x) {
  double worst = -kInf;
  for (const Block& b : pb.blocks) {
    if (b.size == 0) continue;
    Eigen::SelfAdjointEigenSolver<Mat> es(block_matrix(b, x), Eigen::EigenvaluesOnly);
    worst = std::max(worst, es.eigenvalues().maxCoeff());
  }
  return worst;
}

/// Start point strictly inside the bounds: x0 where it is, else a step in from the violated
/// bound (scaled to the bound's magnitude, at most half the interval).
Vec interior_start(const Problem& pb, const Vec& x0) {
  Vec x = x0.size() == pb.num_vars() ? x0 : Vec::Zero(pb.num_vars());
  for (int j = 0; j < pb.num_vars(); ++j) {
    const double l = pb.vars[j].lower;
    const double u = pb.vars[j].upper;
    if (l == u) {
      x(j) = l;
      continue;
    }
    const double half = 0.5 * (u - l);  // +inf when a bound is infinite
    if (!(x(j) > l)) x(j) = l + std::min(std::max(1.0, 1e-3 * std::abs(l)), half);
    if (!(x(j) < u)) x(j) = u - std::min(std::max(1.0, 1e-3 * std::abs(u)), half);
  }
  return x;
}

struct Run {
  const SolverSettings& settings;
  Clock::time_point start;
  int iterations = 0;
  bool time_up() const {
    return std::chrono::duration<double>(Clock::now() - start).count() > settings.time_limit_s;
  }
};

enum class PathOutcome { Converged, Stopped, Unbounded, IterationLimit, TimeLimit, Stalled, Singular, Infeasible };

struct PathReport {
  PathOutcome outcome = PathOutcome::Converged;
  double t = 0.0;
  double gap = kInf;    ///< m/t at the last completed centring (primal–dual: the gap estimate, a bound when r = 0)
  std::string converged_by;  ///< primal–dual Converged: which test passed, with its numbers
  std::string detail;
};

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

/// Initial t (B&V §11.3.1): minimises ‖t c + ∇φ(x)‖ in the H⁻¹ norm, falling back to 1 (also
/// when H is singular: the regularised H⁻¹ of a direction no block sees makes the ratio
/// meaningless, e.g. the phase-1 line x + d·1, s + d of a block λI − A).
double initial_t(Barrier& bar, const IProblem& ip, bool* factorised = nullptr) {
  if (factorised) *factorised = false;
  bar.derivatives(0.0);
  if (!bar.factorize() || bar.regularized()) return 1.0;
  if (factorised) *factorised = true;
  const Vec hc = bar.solve(ip.c);
  const Vec hg = bar.solve(bar.gradient());
  const double den = ip.c.dot(hc);
  const double t = -ip.c.dot(hg) / den;
  if (!std::isfinite(t) || !(den > 0.0) || t <= 0.0) return 1.0;
  return std::clamp(t, 1e-8, 1e8);
}

/// The path-following loop on one internal problem from a strictly feasible point.
/// `stop_after_step` ends the run early (phase 1: x strictly feasible); `after_center` may declare
/// infeasibility (phase 1: the lower bound s − m/t > 0) by returning a message.
PathReport follow_path(Barrier& bar, const IProblem& ip, Run& run,
                       const std::function<bool(const Vec&)>& stop_after_step,
                       const std::function<std::string(const Vec&, double gap)>& after_center,
                       const char* phase, double t_max = kInf) {
  PathReport rep;
  double t = std::min(initial_t(bar, ip), t_max);
  const double cnorm = ip.c.norm();
  for (;;) {
    double prev_lambda2 = kInf;
    for (;;) {
      if (run.iterations >= run.settings.max_iterations) {
        rep.outcome = PathOutcome::IterationLimit;
        return rep;
      }
      if (run.time_up()) {
        rep.outcome = PathOutcome::TimeLimit;
        return rep;
      }
      double lambda2 = 0.0;
      double step = 0.0;
      const StepOutcome so = bar.newton_step(t, lambda2, step);
      if (run.settings.verbose)
        std::fprintf(stderr, "barrier %s:   t = %.3e  lambda^2 = %.3e  step = %.3e\n", phase, t, lambda2, step);
      if (so == StepOutcome::Centered) break;
      if (so == StepOutcome::Singular) {
        rep.outcome = PathOutcome::Singular;
        rep.detail = "Newton step not computable (matrix singular or ill-conditioned) at t = " + fmt(t);
        return rep;
      }
      if (so == StepOutcome::Stalled) {
        rep.outcome = PathOutcome::Stalled;
        rep.detail = "line search stalled at t = " + std::to_string(t) +
                     ", Newton decrement² = " + std::to_string(lambda2);
        return rep;
      }
      ++run.iterations;
      const Vec& x = bar.x();
      if (stop_after_step && stop_after_step(x)) {
        rep.outcome = PathOutcome::Stopped;
        return rep;
      }
      if (ip.c.dot(x) < -kUnbounded * (1.0 + cnorm) || x.lpNorm<Eigen::Infinity>() > kDiverged) {
        rep.outcome = PathOutcome::Unbounded;
        return rep;
      }
      if (lambda2 < kDecrementFloor && lambda2 >= 0.5 * prev_lambda2) break;  // rounding floor
      prev_lambda2 = lambda2;
    }
    rep.t = t;
    rep.gap = ip.barrier_parameter / t;
    const double obj = ip.c.dot(bar.x());
    if (run.settings.verbose)
      std::fprintf(stderr, "barrier %s: t = %.3e  c'x = %.10e  gap bound = %.3e  newton steps = %d\n",
                   phase, t, obj, rep.gap, run.iterations);
    if (after_center) {
      std::string msg = after_center(bar.x(), rep.gap);
      if (!msg.empty()) {
        rep.outcome = PathOutcome::Infeasible;
        rep.detail = std::move(msg);
        return rep;
      }
    }
    if (rep.gap <= run.settings.tolerance * std::max(1.0, std::abs(obj))) {
      rep.outcome = PathOutcome::Converged;
      return rep;
    }
    t *= kMu;
  }
}

/// Primal–dual path following (HKM direction with Mehrotra's predictor–corrector; Helmberg,
/// Rendl, Vanderbei & Wolkowicz 1996, Kojima et al. 1997, Monteiro 1997 — what SDPA does) on the
/// same structured Newton matrix: B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹) is the barrier Hessian with
/// the dual iterate X_k in place of Z_k⁻¹/t, so sparsity, CHOLMOD and per-block cost are the
/// same. The primal iterate stays strictly feasible (step to a fraction τ of the boundary).
///
/// Gap estimate. With the dual residual r = c + Σ tr(F X) − w_l + w_u, for any feasible x*
///   cᵀx − p* <= Σ tr(X Z) + Σ w·slack + rᵀ(x − x*).
/// The run uses  bound = Σ tr(XZ) + Σ w·slack + max_j |r_j|·max(1, |x_j|) (residual_term), a
/// bound when r = 0 and an estimate otherwise: the residual term counts one variable at full
/// weight, each residual paired with its own variable (a sum over all of them would ask for
/// residuals below the rounding of r itself). Until 2026-12 it was ‖r‖∞·max(1, ‖x‖∞), which
/// pairs the residual of a size-1 variable with a gain near its bound 1e4: on the fjrm-z2 row
/// that put the stop on a knife edge (bound 1.48e-5 against the limit 1.76e-5 with the residual
/// at its rounding floor 1.5e-9), and a change of rounding (another kernel, -march=native) turned
/// 20 iterations into a 42-iteration stall at the same objective. It stops when
/// bound <= 100·tolerance·s, s = max(1, |cᵀx|), and the gap Σ tr(XZ) + Σ w·slack is at most
/// max(tolerance·s, bound − gap): once the gap is below the residual term, which at the
/// residual's rounding floor does not fall with it, more iterations cannot lower the bound (that
/// second branch only in phase 2, with the term at least half its previous value and the last step
/// not damped). When
/// only the residual term is too large it first tries an exact dual correction
/// (Barrier::certified_gap). A plain relative residual test is not enough: with P or the gains
/// near 1e4 a residual of 1e-8 moved the claimed optimum by 6e-6 relative on a reduced
/// lipschitz problem (residual term 5e-3: rejected here).
/// The run reports Stalled when neither the gap nor ‖r‖∞ has dropped by 10 % in 15
/// iterations, or the steps vanish; the backend then finishes with the primal method.
PathReport follow_path_pd(Barrier& bar, const IProblem& ip, Run& run,
                          const std::function<bool(const Vec&)>& stop_after_step,
                          const std::function<std::string(const Vec&, double gap)>& after_center,
                          const char* phase) {
  PathReport rep;
  bool factorised = false;
  const double t0 = initial_t(bar, ip, &factorised);
  bar.init_dual(1.0 / t0);
  // The first iteration uses the factor initial_t left (reuse_barrier_matrix), unless a gap
  // certificate (certified_gap) has factorised its own matrix since.
  bool first = factorised;
  const long initial_factor = bar.factor_generation();
  const double m = ip.barrier_parameter;
  const double cnorm = ip.c.norm();
  constexpr double kTau = 0.95;  // fraction of the step to the boundary (SDPA uses 0.9–0.95)
  constexpr int kStallIterations = 15;
  constexpr int kCertifyAttempts = 3;  // each costs one assembly and factorisation
  // The residual term counts one variable at full weight, a pessimistic estimate of
  // rᵀ(x − x*): it may exceed the tolerance by this factor (measured with the earlier
  // ‖r‖∞·‖x‖∞ term: the false optimum it guards against was 1e5 above it, the problem-set
  // lipschitz problem stalled 30 above).
  constexpr double kResidualSlack = 100.0;
  double best_gap = kInf, best_res = kInf;
  int since_best = 0, certify_attempts = 0;
  double best_bound = kInf;
  double prev_res_term = kInf;  // the residual term one iteration earlier
  bool last_damped = false;     // the last step came from a damped factor (kCollapse)
  Barrier::PdState best;
  // On a stall or failure: back to the iterate with the smallest gap bound.
  auto give_up = [&](PathOutcome outcome, std::string detail) {
    if (std::isfinite(best_bound)) {
      bar.pd_restore(best);
      rep.gap = best_bound;
    }
    rep.outcome = outcome;
    rep.detail = std::move(detail);
    return rep;
  };
  for (;;) {
    const double gap = bar.complementarity();
    const Vec r = bar.dual_residual();
    const double bound = gap + residual_term(r, bar.x());
    const double obj = ip.c.dot(bar.x());
    rep.gap = bound;
    rep.t = m / gap;
    if (run.settings.verbose)
      std::fprintf(stderr, "barrier %s (primal-dual): c'x = %.10e  gap = %.3e  |r|_inf = %.3e  bound = %.3e  steps = %d\n",
                   phase, obj, gap, r.lpNorm<Eigen::Infinity>(), bound, run.iterations);
    if (after_center) {
      // A claim from the gap (phase 1: "no strictly feasible point") needs a true bound, and
      // `bound` is one only when r = 0: its residual term assumes x* near x, which fails far from
      // the optimum. Measured: a least-norm gain problem, feasible with ‖W‖ ~ 1e3, was declared
      // infeasible after one iteration from x = 0 (s − bound = 22.9 > 0). So a claim is made
      // only if it survives the gap of an exactly dual-feasible correction (certified_gap).
      std::string msg = after_center(bar.x(), bound);
      if (!msg.empty()) {
        const double cert = bar.certified_gap();
        if (run.settings.verbose)
          std::fprintf(stderr, "barrier %s (primal-dual):   claim from the gap estimate; certified gap = %.3e\n", phase, cert);
        msg = std::isfinite(cert) ? after_center(bar.x(), cert) : std::string();
      }
      if (!msg.empty()) {
        rep.outcome = PathOutcome::Infeasible;
        rep.detail = std::move(msg);
        return rep;
      }
    }
    const double target = run.settings.tolerance * std::max(1.0, std::abs(obj));
    // Converged once the bound is within the residual allowance and the complementarity is no
    // longer what limits it: below the tolerance, or below the residual term (bound − gap) once
    // that term has stopped falling (it is at least half what it was one iteration earlier: at
    // the rounding floor of r it does not fall with the gap, so further iterations cannot lower
    // the bound below it). Measured at r = 1024 (synthetic): bound 5.5e-7 after 45 iterations,
    // against 9.3e-7 after 61 when the complementarity alone had to reach 1e-8. The residual
    // branch is not taken in phase 1 (stop_after_step: there "converged" means no feasible point
    // was reached) nor right after a damped step (kCollapse), whose residual δ·dx is spread over
    // many variables, where the max-based residual term underestimates its effect.
    const double res_term = bound - gap;
    const bool residual_floor = !stop_after_step && !last_damped && res_term >= 0.5 * prev_res_term;
    prev_res_term = res_term;
    if (bound <= kResidualSlack * target && (gap <= target || (residual_floor && gap <= res_term))) {
      rep.outcome = PathOutcome::Converged;
      rep.converged_by = "gap tr(XZ) + w·slack = " + fmt(gap) +
                         (gap <= target ? " <= tolerance·max(1, |cᵀx|)" : " <= the dual-residual term") +
                         "; with that term the duality-gap estimate is " + fmt(bound) +
                         " <= 100·tolerance·max(1, |cᵀx|)";
      return rep;
    }
    if (bound < best_bound) {
      best_bound = bound;
      bar.save_pd_state(best);
    }
    if (gap <= target && bound > kResidualSlack * target && certify_attempts++ < kCertifyAttempts) {
      // The complementarity is there, the residual term is not: try the exact dual correction.
      const double cert = bar.certified_gap();
      if (run.settings.verbose)
        std::fprintf(stderr, "barrier %s (primal-dual):   certified gap after the dual correction = %.3e\n", phase, cert);
      if (cert <= target) {
        rep.gap = cert;
        rep.outcome = PathOutcome::Converged;
        rep.converged_by = "duality-gap bound of an exactly dual-feasible correction = " + fmt(cert) +
                           " <= tolerance·max(1, |cᵀx|)";
        return rep;
      }
    }
    const double res = r.lpNorm<Eigen::Infinity>();
    if (gap < 0.9 * best_gap || res < 0.9 * best_res) {  // progress in either
      best_gap = std::min(best_gap, gap);
      best_res = std::min(best_res, res);
      since_best = 0;
    } else if (++since_best >= kStallIterations) {
      return give_up(PathOutcome::Stalled, "primal-dual made no progress in " + std::to_string(kStallIterations) +
                                               " iterations; best gap bound " + fmt(best_bound));
    }
    if (run.iterations >= run.settings.max_iterations) {
      rep.outcome = PathOutcome::IterationLimit;
      return rep;
    }
    if (run.time_up()) {
      rep.outcome = PathOutcome::TimeLimit;
      return rep;
    }
    const double mu = gap / m;
    bool matrix_ok = true;
    if (first && bar.factor_generation() == initial_factor)
      bar.reuse_barrier_matrix(1.0 / t0);
    else
      matrix_ok = bar.pd_matrix();
    first = false;
    if (!matrix_ok || !bar.pd_direction(0.0, false))
      return give_up(PathOutcome::Singular, "primal-dual Newton matrix singular; best gap bound " + fmt(best_bound));
    double ap = 0.0, ad = 0.0;
    bar.max_steps(ap, ad, 1.0 / kTau);
    if (std::min(ap, ad) < kCollapse && gap <= std::sqrt(run.settings.tolerance) * std::max(1.0, std::abs(obj))) {
      // Step collapse near the end of the path (see kCollapse): the affine direction of the
      // damped factor, if it goes further; the corrector then solves with the same factor.
      const double ap0 = ap, ad0 = ad;
      bar.keep_direction();
      bool better = false;
      if (bar.damp_factor() && bar.pd_direction(0.0, false)) {
        bar.max_steps(ap, ad, 1.0 / kTau);
        // Kept only if it goes further and the dual residual it leaves (B dx − rhs, weighted as
        // in the gap estimate) is within what the stopping rule accepts: measured on the
        // unit-test lipschitz family at r = 256 (κ_W = 1e4, gains near 1e4), damped directions
        // with 1.5e-5 there (1500·target) took the run from optimal in 43 iterations to a stall
        // at a gap estimate of 1.3e-5; on the synthetic r = 1024 row they leave 9.5e-7 (70·target).
        const double e = bar.direction_residual_term();
        if (run.settings.verbose)
          std::fprintf(stderr, "barrier %s (primal-dual):   damped affine direction: steps %.3e %.3e (plain %.3e %.3e), residual term %.3e\n",
                       phase, ap, ad, ap0, ad0, e);
        better = std::min(ap, ad) > std::min(ap0, ad0) && e <= kResidualSlack * target;
      }
      if (!better) {  // the plain direction, and its factor for the corrector (damp_factor
                      // replaced it, also when its own factorisation failed)
        if (!bar.undamp_factor())
          return give_up(PathOutcome::Singular, "primal-dual Newton matrix singular; best gap bound " + fmt(best_bound));
        bar.restore_direction();
        ap = ap0;
        ad = ad0;
      }
    }
    const double ap_aff = ap, ad_aff = ad;
    const double mu_aff = bar.complementarity_after(std::min(1.0, ap), std::min(1.0, ad)) / m;
    const double sigma = std::clamp(std::pow(std::max(mu_aff, 0.0) / mu, 3.0), 0.0, 1.0);
    bar.store_affine();
    if (!bar.pd_direction(sigma * mu, true))
      return give_up(PathOutcome::Singular, "primal-dual corrector not finite; best gap bound " + fmt(best_bound));
    bar.max_steps(ap, ad, 1.0 / kTau);
    // Safeguard of the corrector (Mehrotra 1992 §7; Gondzio 1996; SDPT3 does the same): the
    // second-order term is a guess from the affine direction, and far from the central path it can
    // point almost straight out of the cone. On the lipschitz family at r = 256 that gave
    // corrector steps of 1e-8–1e-4 against affine steps of 1e-3–1e-1, for 70 iterations at a
    // nearly constant gap. When the corrected step is less than half the affine one, the plain
    // centred direction (same σμ, no second-order term) is taken instead if it goes further.
    if (std::min(ap, ad) < 0.5 * std::min({1.0, ap_aff, ad_aff})) {
      const double ap_c = ap, ad_c = ad;
      bar.keep_direction();
      if (bar.pd_direction(sigma * mu, false)) {
        bar.max_steps(ap, ad, 1.0 / kTau);
        if (!(std::min(ap, ad) > std::min(ap_c, ad_c))) {
          bar.restore_direction();
          ap = ap_c;
          ad = ad_c;
        }
      } else {
        bar.restore_direction();
        ap = ap_c;
        ad = ad_c;
      }
    }
    ap = std::min({1.0, kTau * ap, bar.max_primal_move()});
    ad = std::min(1.0, kTau * ad);
    if (run.settings.verbose) {
      double clo = 0.0, chi = 0.0;
      int cw = -1;
      bar.centrality(mu, clo, chi, cw);
      std::fprintf(stderr, "barrier %s (primal-dual):   sigma = %.2e  step primal = %.3e  dual = %.3e  aff %.3e %.3e  xz/mu in [%.2e, %.2e] worst block %d (size %d) reg %d damped %d\n", phase,
                   sigma, ap, ad, ap_aff, ad_aff, clo, chi, cw, cw >= 0 ? ip.blocks[cw].size : 0, int(bar.regularized()),
                   int(bar.damped()));
    }
    last_damped = bar.damped();
    if (!(ap > kMinStep) || !bar.pd_update(ap, ad))
      return give_up(PathOutcome::Stalled, "primal-dual step vanished; best gap bound " + fmt(best_bound));
    ++run.iterations;
    const Vec& x = bar.x();
    if (stop_after_step && stop_after_step(x)) {
      rep.outcome = PathOutcome::Stopped;
      return rep;
    }
    if (ip.c.dot(x) < -kUnbounded * (1.0 + cnorm) || x.lpNorm<Eigen::Infinity>() > kDiverged) {
      rep.outcome = PathOutcome::Unbounded;
      return rep;
    }
  }
}

void set_status(SolveResult& r, SolveStatus s, BarrierCode code, std::string message) {
  r.status = s;
  r.raw_status = static_cast<int>(code);
  r.raw_status_name = code_name(code);
  r.message = std::move(message);
}

class BarrierBackend final : public Backend {
 public:
  std::string name() const override { return "barrier"; }

  SolveResult solve(const Problem& problem, const SolverSettings& settings) override {
    const auto start = Clock::now();
    settings.validate();
    problem.validate();
    const int N = problem.num_vars();
    if (settings.x0.size() != 0 && settings.x0.size() != N)
      throw std::invalid_argument("x0 has " + std::to_string(settings.x0.size()) +
                                  " entries, the problem has " + std::to_string(N) + " variables");
    if (!settings.algorithm.empty() && settings.algorithm != "primal" && settings.algorithm != "primal-dual")
      throw std::invalid_argument("algorithm '" + settings.algorithm +
                                  "' is not a barrier algorithm (expected primal or primal-dual)");
    const bool primal_dual = settings.algorithm != "primal";
    bool fell_back = false;
    // Primal–dual, finished by the primal method from its (strictly feasible) point when it
    // stalls: the primal stopping rule needs no dual residual.
    auto follow = [&](Barrier& bar, const IProblem& ip, Run& run,
                      const std::function<bool(const Vec&)>& stop,
                      const std::function<std::string(const Vec&, double)>& after, const char* phase) {
      if (!primal_dual) return follow_path(bar, ip, run, stop, after, phase);
      const Vec start = bar.x();
      PathReport rep = follow_path_pd(bar, ip, run, stop, after, phase);
      if (rep.outcome != PathOutcome::Stalled && rep.outcome != PathOutcome::Singular) return rep;
      // A stall close to the tolerance is rounding at the end of the path (the dual residual
      // stops falling once Z is ill-conditioned): keep the best point with its gap bound, a
      // Feasible result. A stall far from it is a failure of the method: the primal method
      // from the start point (its stopping rule needs no dual residual).
      if (rep.gap <= std::sqrt(settings.tolerance) * std::max(1.0, std::abs(ip.c.dot(bar.x())))) return rep;
      fell_back = true;
      const std::string why = rep.detail;
      if (!bar.set_point(start)) return rep;
      rep = follow_path(bar, ip, run, stop, after, phase);
      rep.detail = why + "; the primal method from the start point" + (rep.detail.empty() ? "" : ": " + rep.detail);
      return rep;
    };
    SolveResult res;
    res.backend = name();
    auto finish = [&](SolveResult& r, const Vec& x) -> SolveResult {
      r.x = x;
      r.objective = problem.c.dot(x);
      r.worst_lambda_max = worst_lambda_max(problem, x);
      r.time_s = std::chrono::duration<double>(Clock::now() - start).count();
      return r;
    };

    Vec x = interior_start(problem, settings.x0);
    if (problem.has_bilinear()) {
      set_status(res, SolveStatus::NumericalError, BarrierCode::BilinearUnsupported,
                 "barrier backend: affine problems only; use ipopt for max-alpha");
      return finish(res, x);
    }

    // Which variables the blocks see; a variable no block sees only matters through c.
    std::vector<char> in_block(N, 0);
    for (const Block& b : problem.blocks)
      for (const Coef& cf : b.coefs)
        if (cf.var >= 0) in_block[cf.var] = 1;
    for (int j = 0; j < N; ++j) {
      const Variable& v = problem.vars[j];
      if (in_block[j] || v.lower == v.upper) continue;
      const double cj = problem.c(j);
      if ((cj > 0.0 && !std::isfinite(v.lower)) || (cj < 0.0 && !std::isfinite(v.upper))) {
        set_status(res, SolveStatus::Unbounded, BarrierCode::Unbounded,
                   "variable '" + v.name + "' is in no block, has c = " + fmt(cj) +
                       " and no bound in its descent direction");
        return finish(res, x);
      }
    }

    Run run{settings, start};

    // ---- phase 1 (only when x0 is not strictly feasible) ----
    const double v0 = worst_lambda_max(problem, x) + problem.epsilon;
    if (!(v0 < 0.0)) {
      std::vector<int> to_int(N, -1);
      int nv = 0;
      for (int j = 0; j < N; ++j)
        if (in_block[j] && problem.vars[j].lower != problem.vars[j].upper) to_int[j] = nv++;
      Vec c1 = Vec::Zero(nv + 1);
      c1(nv) = 1.0;
      const IProblem ip1 = build_internal(problem, to_int, x, true, c1);
      Barrier bar1(ip1);
      Vec xi(nv + 1);
      for (int j = 0; j < N; ++j)
        if (to_int[j] >= 0) xi(to_int[j]) = x(j);
      xi(nv) = v0 + std::max(1.0, 0.1 * std::abs(v0));
      if (!bar1.set_point(xi)) {
        set_status(res, SolveStatus::NumericalError, BarrierCode::FactorizationFailed,
                   "phase 1: the shifted start point is not strictly feasible (rounding)");
        return finish(res, x);
      }
      double s_lower = -kInf;
      // Stop as soon as x itself is strictly feasible with a margin: s < 0 implies it, but s
      // bounds the worst block's λ_max + ε from above, so x is often well inside while s > 0
      // (s is only a slack; phase 2 starts from x).
      auto stop = [&](const Vec& z) { return z(nv) < 0.0 || bar1.feasible_without_s(z(nv)); };
      // s* >= s − gap when gap is a true bound. The primal–dual path calls this first with its
      // gap estimate and, when that would make a claim, again with a certified gap; so only the
      // call that returns a claim sets s_lower (no maximum over estimates).
      auto infeasible = [&](const Vec& z, double gap) -> std::string {
        const double s = z(nv);
        const double lower = s - gap;
        if (lower > 0.0) {
          s_lower = lower;
          return "phase 1: no point satisfies every block with margin ε; optimum s* in [" +
                 fmt(s_lower) + ", " + fmt(s) + "] > 0 (s* = min over x of max_k λ_max(M_k) + ε)";
        }
        if (s >= 0.0 && gap <= settings.tolerance * std::max(1.0, std::abs(s))) {
          s_lower = lower;
          return "phase 1: converged to s* = " + fmt(s) + " (lower bound " + fmt(s_lower) +
                 "): no strictly feasible point with margin ε";
        }
        return {};
      };
      const PathReport rep = follow(bar1, ip1, run, stop, infeasible, "phase 1");
      for (int j = 0; j < N; ++j)
        if (to_int[j] >= 0) x(j) = bar1.x()(to_int[j]);
      res.iterations = run.iterations;
      switch (rep.outcome) {
        case PathOutcome::Stopped: break;
        case PathOutcome::Infeasible:
          set_status(res, SolveStatus::Infeasible,
                     s_lower > 0.0 ? BarrierCode::PhaseOneInfeasible : BarrierCode::NoStrictInterior,
                     rep.detail);
          return finish(res, x);
        case PathOutcome::Converged:  // gap closed with s >= 0 is handled by `infeasible`
        case PathOutcome::Stalled:
          set_status(res, SolveStatus::NumericalError, BarrierCode::Stalled,
                     "phase 1 stopped without a feasible point (s = " + fmt(bar1.x()(nv)) +
                         (rep.detail.empty() ? std::string(")") : "): " + rep.detail));
          return finish(res, x);
        case PathOutcome::Unbounded:
          set_status(res, SolveStatus::NumericalError, BarrierCode::Unbounded,
                     "phase 1 diverged (a variable grew beyond 1e15) with s = " + fmt(bar1.x()(nv)));
          return finish(res, x);
        case PathOutcome::IterationLimit:
          set_status(res, SolveStatus::IterationLimit, BarrierCode::IterationLimit,
                     "iteration limit in phase 1 (s = " + fmt(bar1.x()(nv)) + ")");
          return finish(res, x);
        case PathOutcome::TimeLimit:
          set_status(res, SolveStatus::TimeLimit, BarrierCode::TimeLimit,
                     "time limit in phase 1 (s = " + fmt(bar1.x()(nv)) + ")");
          return finish(res, x);
        case PathOutcome::Singular:
          set_status(res, SolveStatus::NumericalError, BarrierCode::FactorizationFailed,
                     "phase 1: " + rep.detail);
          return finish(res, x);
      }
    }

    // ---- phase 2 ----
    std::vector<int> to_int(N, -1);
    int nv = 0;
    for (int j = 0; j < N; ++j) {
      const Variable& v = problem.vars[j];
      if (v.lower != v.upper && (in_block[j] || problem.c(j) != 0.0)) to_int[j] = nv++;
    }
    if (nv == 0) {
      const bool ok = worst_lambda_max(problem, x) + problem.epsilon < 0.0;
      set_status(res, ok ? SolveStatus::Optimal : SolveStatus::Infeasible, BarrierCode::TrivialProblem,
                 ok ? "no free variable; every block holds" : "no free variable and a block fails");
      return finish(res, x);
    }
    Vec c2(nv);
    Vec xi(nv);
    for (int j = 0; j < N; ++j)
      if (to_int[j] >= 0) {
        c2(to_int[j]) = problem.c(j);
        xi(to_int[j]) = x(j);
      }
    const IProblem ip2 = build_internal(problem, to_int, x, false, c2);
    Barrier bar2(ip2);
    if (!bar2.set_point(xi)) {
      set_status(res, SolveStatus::NumericalError, BarrierCode::FactorizationFailed,
                 "the phase-1 point is not strictly feasible for phase 2 (rounding)");
      return finish(res, x);
    }
    auto copy_back = [&]() {
      for (int j = 0; j < N; ++j)
        if (to_int[j] >= 0) x(j) = bar2.x()(to_int[j]);
    };
    if (c2.isZero(0.0)) {  // a feasibility problem: any strictly feasible point is optimal
      set_status(res, SolveStatus::Optimal, BarrierCode::Converged, "feasible point found (c = 0)");
      return finish(res, x);
    }
    fell_back = false;
    const PathReport rep = follow(bar2, ip2, run, nullptr, nullptr, "phase 2");
    copy_back();
    res.iterations = run.iterations;
    const std::string gap =
        (primal_dual && !fell_back ? "duality-gap bound tr(XZ) + w·slack (+ residual term) = " : "duality-gap bound m/t = ") +
        fmt(rep.gap);
    switch (rep.outcome) {
      case PathOutcome::Converged:
        set_status(res, SolveStatus::Optimal, BarrierCode::Converged,
                   primal_dual && !fell_back ? rep.converged_by
                                             : gap + " <= tolerance·max(1, |cᵀx|)" + (fell_back ? " (" + rep.detail + ")" : ""));
        break;
      case PathOutcome::Unbounded:
        set_status(res, SolveStatus::Unbounded, BarrierCode::Unbounded,
                   "cᵀx = " + fmt(problem.c.dot(x)) + " or a variable diverged along the central path");
        break;
      case PathOutcome::IterationLimit:
        set_status(res, SolveStatus::IterationLimit, BarrierCode::IterationLimit,
                   "iteration limit (feasible point, " + gap + ")");
        break;
      case PathOutcome::TimeLimit:
        set_status(res, SolveStatus::TimeLimit, BarrierCode::TimeLimit,
                   "time limit (feasible point, " + gap + ")");
        break;
      case PathOutcome::Stalled:
        set_status(res, SolveStatus::Feasible, BarrierCode::Stalled,
                   rep.detail + "; feasible point, last " + gap);
        break;
      case PathOutcome::Singular:
        set_status(res, SolveStatus::Feasible, BarrierCode::FactorizationFailed,
                   rep.detail + "; feasible point, last " + gap);
        break;
      case PathOutcome::Stopped:
      case PathOutcome::Infeasible:  // not produced without callbacks
        set_status(res, SolveStatus::NumericalError, BarrierCode::Stalled, "unexpected path outcome");
        break;
    }
    return finish(res, x);
  }
};

}  // namespace

namespace {

/// The test entry points' common input checks: a valid problem and an x of its size.
void check_point(const Problem& problem, const Vec& x) {
  problem.validate();
  if (x.size() != problem.num_vars())
    throw std::invalid_argument("x has " + std::to_string(x.size()) + " entries, the problem has " +
                                std::to_string(problem.num_vars()) + " variables");
}

/// The internal problem with every variable free (internal index = original index); affine only.
IProblem all_free_internal(const Problem& problem, const Vec& x) {
  if (problem.has_bilinear())
    throw std::invalid_argument("barrier backend: affine problems only; use ipopt for max-alpha");
  std::vector<int> to_int(problem.num_vars());
  for (int j = 0; j < problem.num_vars(); ++j) to_int[j] = j;
  return build_internal(problem, to_int, x, false, problem.c);
}

}  // namespace

BarrierEvaluation evaluate_barrier(const Problem& problem, const Vec& x, double t) {
  check_point(problem, x);
  if (!std::isfinite(t) || t < 0.0)
    throw std::invalid_argument("t must be finite and >= 0, got " + std::to_string(t));
  const IProblem ip = all_free_internal(problem, x);
  BarrierEvaluation ev;
  Barrier bar(ip);
  // Blocks without variables are constant: build_internal drops them (they add a constant to
  // f_t and nothing to its derivatives), so check and add them here.
  double constant = 0.0;
  for (const Block& b : problem.blocks) {
    bool has_var = false;
    for (const Coef& cf : b.coefs) has_var = has_var || cf.var >= 0;
    if (has_var || b.size == 0) continue;
    Eigen::LLT<Mat> llt(-block_matrix(b, x) - problem.epsilon * Mat::Identity(b.size, b.size));
    if (llt.info() != Eigen::Success) return ev;
    constant -= 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  }
  if (!bar.set_point(x)) return ev;
  ev.feasible = true;
  ev.value = bar.value(t) + constant;
  bar.derivatives(t);
  ev.gradient = bar.gradient();
  ev.hessian = bar.dense_hessian();
  return ev;
}

namespace {
/// A Barrier at (x, X) with the primal–dual Newton matrix assembled (evaluate_pd_matrix,
/// solve_pd_system); checks the input as they document.
void assemble_at(const Vec& x, const std::vector<Mat>& X, const IProblem& ip, Barrier& bar) {
  if (!bar.set_point(x)) throw std::invalid_argument("x is not strictly inside the blocks and bounds");
  std::vector<Mat> Xi;
  for (const IBlock& b : ip.blocks) Xi.push_back(X[b.original]);
  bar.set_dual(Xi);
  bar.assemble_pd_matrix();
}
void check_dual(const Problem& problem, const Vec& x, const std::vector<Mat>& X) {
  check_point(problem, x);
  if (X.size() != problem.blocks.size())
    throw std::invalid_argument("X has " + std::to_string(X.size()) + " blocks, the problem has " +
                                std::to_string(problem.blocks.size()));
  for (std::size_t k = 0; k < X.size(); ++k)
    if (X[k].rows() != problem.blocks[k].size || X[k].cols() != problem.blocks[k].size)
      throw std::invalid_argument("X[" + std::to_string(k) + "] is not " + std::to_string(problem.blocks[k].size) +
                                  " x " + std::to_string(problem.blocks[k].size));
}
}  // namespace

Mat evaluate_pd_matrix(const Problem& problem, const Vec& x, const std::vector<Mat>& X) {
  check_dual(problem, x, X);
  const IProblem ip = all_free_internal(problem, x);
  Barrier bar(ip);
  assemble_at(x, X, ip, bar);
  return bar.dense_hessian();
}

PdSystemSolve solve_pd_system(const Problem& problem, const Vec& x, const std::vector<Mat>& X, const Vec& rhs) {
  check_dual(problem, x, X);
  if (rhs.size() != problem.num_vars())
    throw std::invalid_argument("rhs has " + std::to_string(rhs.size()) + " entries, the problem has " +
                                std::to_string(problem.num_vars()) + " variables");
  const IProblem ip = all_free_internal(problem, x);
  Barrier bar(ip);
  assemble_at(x, X, ip, bar);
  PdSystemSolve out;
  out.factorized = bar.system().factorize();
  out.border = bar.system().border_size();
  if (out.factorized) {
    out.unrefined = bar.system().unrefined_solve(rhs);
    out.solution = bar.system().solve(rhs);
  }
  return out;
}

std::unique_ptr<Backend> make_barrier_backend() { return std::make_unique<BarrierBackend>(); }

}  // namespace tsobs::synth
