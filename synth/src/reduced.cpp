// The reduced formulation (reduced.hpp, docs/design.md §4): W_i eliminated by the projection lemma.
// The gains are recovered in gain_recovery.cpp.
//
// The reduced problem is derived from build_formulation's full problem (bound_w = none) by
// projecting each rule block's coefficient matrices, N_Vᵀ F_kj N_V: the projection is linear, so
// the reduced block is exactly N_Vᵀ M_k(x) N_V, and the W_i coefficients project to zero
// because V N_V = 0 (checked). Working on the built problem rather than re-deriving the blocks
// keeps one source of truth for the conditions (conditions.cpp) — including the margin ε, the
// fixed α, the normalisation and the margin variable t.

#include "tsobs/synth/reduced.hpp"
#include "reduced_basis.hpp"
#include "tsobs/model/format.hpp"

#include "tsobs/synth/backend.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tsobs::synth {
namespace {

using detail::blkdiag_identity;
using detail::check_applicable;
using detail::CSplit;
using detail::split_c;


Mat dense_symmetric(const std::vector<Coef>& coefs, int var, int size) {
  Mat F = Mat::Zero(size, size);
  for (const Coef& c : coefs)
    if (c.var == var) {
      F(c.row, c.col) += c.value;
      if (c.row != c.col) F(c.col, c.row) += c.value;
    }
  return F;
}

}  // namespace

Formulation build_reduced_formulation(const TSModel& model, const DesignSettings& settings) {
  settings.validate();
  check_applicable(settings);
  const Formulation full = build_formulation(model, settings);
  const Problem& fp = full.problem;
  const int N = fp.num_vars();

  std::vector<char> is_w(N, 0);
  for (const auto& gain : full.W_index)
    for (const auto& row : gain)
      for (int idx : row)
        if (idx >= 0) is_w[idx] = 1;

  Formulation red = full;
  red.problem = Problem{};
  Problem& rp = red.problem;
  rp.epsilon = fp.epsilon;
  std::vector<int> map(N, -1);
  for (int j = 0; j < N; ++j)
    if (!is_w[j]) map[j] = rp.add_var(fp.vars[j].name, fp.vars[j].lower, fp.vars[j].upper);
  rp.c = Vec::Zero(rp.num_vars());
  for (int j = 0; j < N; ++j)
    if (map[j] >= 0) rp.c(map[j]) = fp.c(j);

  const CSplit cs = split_c(model.C);
  red.bound_blocks.clear();
  for (std::size_t k = 0; k < fp.blocks.size(); ++k) {
    const Block& b = fp.blocks[k];
    const bool bound = std::find(full.bound_blocks.begin(), full.bound_blocks.end(), static_cast<int>(k)) !=
                       full.bound_blocks.end();
    if (bound) {
      Block nb = b;
      for (Coef& c : nb.coefs) {
        if (c.var >= 0 && is_w[c.var])
          throw std::logic_error("reduced formulation: bound block '" + b.name + "' has a gain variable");
        if (c.var >= 0) c.var = map[c.var];
      }
      red.bound_blocks.push_back(static_cast<int>(rp.blocks.size()));
      rp.blocks.push_back(std::move(nb));
      continue;
    }
    // A rule block: M = Q(P, γ|β², t) − He(U W V), projected onto ker V = range N_V.
    const Mat NV = blkdiag_identity(cs.kernel, b.size);
    if (NV.cols() == 0) continue;  // C of full rank and no (2,2) block: W alone satisfies it
    std::vector<int> vars;
    for (const Coef& c : b.coefs) vars.push_back(c.var);
    std::sort(vars.begin(), vars.end());
    vars.erase(std::unique(vars.begin(), vars.end()), vars.end());
    Block nb;
    nb.name = b.name + " (reduced)";
    nb.size = static_cast<int>(NV.cols());
    for (int var : vars) {
      const Mat F = dense_symmetric(b.coefs, var, b.size);
      const Mat Fp = NV.transpose() * F * NV;
      const double scale = std::max(1.0, F.cwiseAbs().maxCoeff());
      // Rounding of the projection: a few eps per product term.
      const double tol = 16.0 * b.size * std::numeric_limits<double>::epsilon() * scale;
      if (var >= 0 && is_w[var]) {
        if (Fp.cwiseAbs().maxCoeff() > 1e3 * tol)
          throw std::logic_error("reduced formulation: gain coefficient of '" + b.name +
                                 "' does not vanish on ker V (the block is not Q − He(U W V), V = [C, 0])");
        continue;
      }
      for (int c = 0; c < nb.size; ++c)
        for (int r = c; r < nb.size; ++r)
          if (std::abs(Fp(r, c)) > tol) nb.coefs.push_back(Coef{var < 0 ? -1 : map[var], r, c, Fp(r, c)});
    }
    rp.blocks.push_back(std::move(nb));
  }

  for (auto& row : red.P_index)
    for (int& idx : row)
      if (idx >= 0) idx = map[idx];
  auto remap = [&](int v) { return v >= 0 ? map[v] : -1; };
  red.gamma_var = remap(full.gamma_var);
  red.beta2_var = remap(full.beta2_var);
  red.t_var = remap(full.t_var);
  red.alpha_var = remap(full.alpha_var);
  red.W_index.clear();
  rp.validate();
  return red;
}

}  // namespace tsobs::synth
