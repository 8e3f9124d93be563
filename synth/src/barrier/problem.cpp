#include "problem.hpp"

#include <algorithm>
#include <cmath>

namespace tsobs::synth::barrier {
namespace {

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

}  // namespace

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

std::vector<const std::vector<int>*> block_var_sets(const IProblem& ip) {
  std::vector<const std::vector<int>*> sets;
  sets.reserve(ip.blocks.size());
  for (const IBlock& b : ip.blocks) sets.push_back(&b.vars);
  return sets;
}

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

}  // namespace tsobs::synth::barrier
