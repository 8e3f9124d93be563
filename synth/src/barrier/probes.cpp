// The barrier's test entry points (tsobs/synth/barrier.hpp): the barrier function, the
// primal–dual Newton matrix and its solve, evaluated with the backend's own machinery.

#include "tsobs/synth/barrier.hpp"

#include "step.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace tsobs::synth {

using namespace barrier;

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
  Barrier bar(ip, BarrierOptions{});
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
  Barrier bar(ip, BarrierOptions{});
  assemble_at(x, X, ip, bar);
  return bar.dense_hessian();
}

PdSystemSolve solve_pd_system(const Problem& problem, const Vec& x, const std::vector<Mat>& X, const Vec& rhs) {
  check_dual(problem, x, X);
  if (rhs.size() != problem.num_vars())
    throw std::invalid_argument("rhs has " + std::to_string(rhs.size()) + " entries, the problem has " +
                                std::to_string(problem.num_vars()) + " variables");
  const IProblem ip = all_free_internal(problem, x);
  Barrier bar(ip, BarrierOptions{});
  assemble_at(x, X, ip, bar);
  PdSystemSolve out;
  out.factorized = bar.system().factorize();
  out.border = bar.system().border_size();
  if (out.factorized) {
    out.unrefined = bar.system().solve(rhs);
    out.solution = bar.solve(rhs);
  }
  return out;
}

}  // namespace tsobs::synth
