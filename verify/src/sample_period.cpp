// The sample-period certificate (docs/design.md §12); the statement is in sample_period.hpp.
//
// Each vertex map is written M = I + T N: Euler N = A_i − G_iC (the rule's, or the Jacobian
// vertex's with the common gain), RK4 N = (κ1 + 2κ2 + 2κ3 + κ4)/6 with the stage recursion
// κ1 = Z1, κ2 = Z2(I + T/2 κ1), κ3 = Z3(I + T/2 κ2), κ4 = Z4(I + T κ3) over a tuple of vertex
// matrices Z_s (each stage has its own convex combination; the map is affine in each). Then
//   MᵀPM − ρ²P = T (c P + He(PN) + T NᵀPN),  c = (1 − ρ²)/T,
// and with the mismatch w = (e, Δ) and e⁺ = [M, TH]w (H = I for lipschitz):
//   [M, TH]ᵀP[M, TH] − ρ² diag(P, 0) + Tσ Π = T (c diag(P, 0) + N(σ) + T K),
//   N(σ) = [He(PN) + σβ²Π₁₁, PH; HᵀP, −σI],  K = [N, H]ᵀ P [N, H] ⪰ 0,  Π = diag(β²Π₁₁, −I),
// Π₁₁ = I (lipschitz) or EᵀE (structured): the blocks of the header divided by T > 0. For Euler N
// does not depend on T and K ⪰ 0, so a block that holds at T with c = 0 holds at every smaller
// period: the certified set is an interval.

#include "tsobs/verify/sample_period.hpp"
#include "tracked.hpp"
#include "tsobs/model/condition.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/model/model_file.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

namespace tsobs::verify {

using namespace detail;

void SamplePeriodSettings::validate() const {
  if (!std::isfinite(margin_factor) || margin_factor < 1.0)
    throw std::invalid_argument("margin_factor must be finite and >= 1, got " + fmt(margin_factor, 3));
  if (!(rate_fraction > 0.0 && rate_fraction < 1.0))
    throw std::invalid_argument("rate_fraction must be in (0, 1), got " + fmt(rate_fraction, 3));
  if (max_rk4_tuples < 1 || max_rk4_search_tuples < 1)
    throw std::invalid_argument("max_rk4_tuples and max_rk4_search_tuples must be >= 1");
  if (!(relative_precision > 0.0 && relative_precision < 1.0))
    throw std::invalid_argument("relative_precision must be in (0, 1), got " + fmt(relative_precision, 3));
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// What the condition's error model needs, checked once (bad input, not a verdict).
struct Problem {
  const TSModel& model;
  const GainsFile& gains;
  const ConditionInfo& info;
  Mat P;                        ///< P̃ = fl((P + Pᵀ)/2)
  Eigen::LLT<Mat> P_chol;       ///< for the generalised eigenvalues λ(X, P)
  std::vector<Tracked> closed;  ///< A_i − G_iC (or J_v − GC), rounding-aware
  bool mismatch = false;        ///< lipschitz / structured: the S-procedure blocks
  Tracked H, Pi11;              ///< the mismatch channel (I or H) and the S-procedure's (1,1) shape
  Certificate continuous;       ///< the continuous certificate: what the guarantee covers, β_req
  double beta = kNaN;           ///< the mismatch bound the S-procedure covers
  Scalar beta2{0.0, 0.0};       ///< β² with its rounding
  double s0 = 1.0;              ///< σ's scale: the continuous condition's multiplier (1/β² or 1)
  std::string vertex_word;      ///< "rule" | "vertex"
};

Problem make_problem(const TSModel& model, const GainsFile& gains, bool other_model) {
  model.validate();
  if (!other_model && !gains.model_fingerprint.empty() && gains.model_fingerprint != model_fingerprint(model))
    throw GainsFileError("model_fingerprint: the gains file was designed for model " + gains.model_fingerprint + " ('" +
                         gains.model_name + "'), this model is " + model_fingerprint(model) + " ('" + model.name + "')");
  gains.validate(model.n(), model.p(), model.rules());
  const ConditionInfo* info = nullptr;
  try {
    info = &condition_info(parse_condition(gains.condition));
  } catch (const std::invalid_argument& e) {
    throw GainsFileError(std::string("condition: ") + e.what());
  }
  const int n = model.n();
  Problem pb{model, gains, *info, 0.5 * (gains.P + gains.P.transpose()), {}, {}, false, {}, {}, {}, kNaN, {0.0, 0.0}, 1.0, ""};
  CertifySettings cs;
  cs.random_combinations = 0;  // only the verdict and what it covers are used
  cs.other_model = other_model;
  pb.continuous = certify(model, gains, cs);
  pb.P_chol.compute(pb.P);
  const std::vector<Mat>& sys = info->on_jacobian_vertices ? model.jacobian_vertices : model.A;
  if (info->on_jacobian_vertices && sys.empty())
    throw GainsFileError(std::string("condition: ") + info->name + " needs the model's Jacobian vertices, the model has none");
  if (info->common_gain && (!gains.common_gain || gains.G.size() != 1))
    throw GainsFileError(std::string("G: ") + info->name + " uses one common gain, the gains file has " +
                         std::to_string(gains.G.size()) + " gains");
  pb.vertex_word = info->on_jacobian_vertices ? "vertex" : "rule";
  const Tracked C = exact(model.C);
  for (std::size_t i = 0; i < sys.size(); ++i) {
    const Mat& G = gains.common_gain ? gains.G[0] : gains.G.at(i);
    pb.closed.push_back(add(exact(sys[i]), mul(exact(G), C), -1.0));
  }
  if (info->has_beta) {
    if (!(std::isfinite(gains.beta) && gains.beta > 0.0))
      throw GainsFileError("beta: the " + gains.condition + " condition needs a finite beta > 0, got " + fmt(gains.beta, 3));
    if (info->needs_mismatch && !model.mismatch)
      throw GainsFileError(std::string("condition: ") + info->name + " needs the model's mismatch H, E; the model has none");
    pb.mismatch = true;
    // The S-procedure needs to cover only the mismatch the domain requires: β_req when the
    // continuous guarantee holds (β_req <= β*, slack a max-beta design has nowhere else), else
    // the tolerable β* itself (the error map's statement, without the observer's).
    const double req = pb.continuous.beta_required;
    pb.beta = pb.continuous.covers_observer && std::isfinite(req) && req > 0.0 && req < gains.beta ? req : gains.beta;
    const double b2 = pb.beta * pb.beta;
    pb.beta2 = {b2, 2.0 * kU * b2 + kEta};  // one rounding, enlarged as in certify.cpp
    if (info->needs_mismatch) {
      pb.H = exact(model.mismatch->H);
      const Tracked E = exact(model.mismatch->E);
      pb.Pi11 = mul(transpose(E), E);  // exactly symmetric: the same products in the same order
      pb.s0 = 1.0;
    } else {
      pb.H = exact(Mat::Identity(n, n));
      pb.Pi11 = exact(Mat::Identity(n, n));
      pb.s0 = 1.0 / b2;
    }
  }
  return pb;
}

/// λ_min(X, P) for symmetric X: the largest c with c P ⪯ X. −∞ when P is not positive definite
/// or X is not finite.
double lambda_min_P(const Problem& pb, const Mat& X) {
  if (pb.P_chol.info() != Eigen::Success || !X.allFinite()) return -kInf;
  const Mat L = pb.P_chol.matrixL();
  const Mat Y = L.triangularView<Eigen::Lower>().solve(L.triangularView<Eigen::Lower>().solve(X).transpose());
  const Mat S = 0.5 * (Y + Y.transpose());
  return Eigen::SelfAdjointEigenSolver<Mat>(S, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
}

/// The T-dependent pieces of one vertex block (rounding-aware): He(PN), NᵀPN and, for the
/// S-procedure, the off-diagonal block PH + T NᵀPH and K₂₂ = HᵀPH.
struct Pieces {
  std::string name;
  Tracked L, Q, B12, K22;
};

Pieces make_pieces(const Problem& pb, const Tracked& N, double T, std::string name) {
  const Tracked P = exact(pb.P);
  const Tracked PN = mul(P, N);
  Pieces pc{std::move(name), add(PN, transpose(PN)), symmetric_part(mul(transpose(N), PN)), {}, {}};
  if (pb.mismatch) {
    const Tracked PH = mul(P, pb.H);
    pc.B12 = add(PH, scale({T, 0.0}, mul(transpose(N), PH)));
    pc.K22 = symmetric_part(mul(transpose(pb.H), PH));
  }
  return pc;
}

/// The block c·diag(P, 0) + N(σ) + T K (rounding-aware), which must be negative definite.
Tracked vertex_block(const Problem& pb, const Pieces& pc, double T, double c, double sigma) {
  const Tracked P = exact(pb.P);
  Tracked b11 = add(add(scale({c, 0.0}, P), pc.L), scale({T, 0.0}, pc.Q));
  if (!pb.mismatch) return b11;
  const double sb = sigma * pb.beta2.value;
  const Scalar sigma_beta2{sb, sigma * pb.beta2.err + 2.0 * kU * sb + kEta};
  b11 = add(b11, scale(sigma_beta2, pb.Pi11));
  const Eigen::Index q = pc.K22.v.rows();
  const Tracked b22 = add(scale({T, 0.0}, pc.K22), scale({sigma, 0.0}, exact(Mat::Identity(q, q))), -1.0);
  return block2x2(b11, pc.B12, transpose(pc.B12), b22);
}

/// The largest computed c with c·diag(P, 0) + N(σ) + TK ≺ 0 at this σ (Schur complement on the
/// −σI block); −∞ when that block is not negative definite.
double best_rate_at(const Problem& pb, const Pieces& pc, double T, double sigma) {
  const Mat X11 = pc.L.v + T * pc.Q.v;
  if (!pb.mismatch) return lambda_min_P(pb, -X11);
  const Eigen::Index q = pc.K22.v.rows();
  const Mat negX22 = sigma * Mat::Identity(q, q) - T * pc.K22.v;
  const Eigen::LLT<Mat> ch(negX22);
  if (ch.info() != Eigen::Success) return -kInf;
  const Mat S = X11 + sigma * pb.beta2.value * pb.Pi11.v + pc.B12.v * ch.solve(pc.B12.v.transpose());
  return lambda_min_P(pb, -S);
}

struct Best {
  double c = -kInf;
  double sigma = 0.0;
};

/// max over σ >= 0 of best_rate_at: concave in σ (the feasible (c, σ) form a convex set), so a
/// coarse geometric grid above σ_min = T λ_max(K₂₂) brackets the maximum and a golden-section
/// search refines it.
Best best_rate(const Problem& pb, const Pieces& pc, double T) {
  if (!pb.mismatch) return {best_rate_at(pb, pc, T, 0.0), 0.0};
  const double k22max = pc.K22.v.allFinite()
                            ? Eigen::SelfAdjointEigenSolver<Mat>(pc.K22.v, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff()
                            : kInf;
  const double sigma_min = T * std::max(0.0, k22max);
  auto at = [&](double k) {
    const double sigma = sigma_min + pb.s0 * std::exp2(k);
    return Best{best_rate_at(pb, pc, T, sigma), sigma};
  };
  Best best;
  double kb = 0.0;
  for (int k = -40; k <= 40; k += 2) {
    const Best b = at(k);
    if (b.c > best.c) {
      best = b;
      kb = k;
    }
  }
  if (!std::isfinite(best.c)) return best;
  double lo = kb - 2.0, hi = kb + 2.0;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double k1 = hi - g * (hi - lo), k2 = lo + g * (hi - lo);
  Best b1 = at(k1), b2 = at(k2);
  for (int it = 0; it < 40; ++it) {
    if (b1.c >= b2.c) {
      hi = k2, k2 = k1, b2 = b1, k1 = hi - g * (hi - lo), b1 = at(k1);
    } else {
      lo = k1, k1 = k2, b1 = b2, k2 = lo + g * (hi - lo), b2 = at(k2);
    }
  }
  for (const Best& b : {b1, b2})
    if (b.c > best.c) best = b;
  return best;
}

/// Calls `visit(N, name)` for every vertex map M = I + T N of the method: the r rules / Jacobian
/// vertices for Euler, the r⁴ stage tuples for RK4 (computed along the tuple tree, so each stage
/// product is formed once per prefix).
void for_each_vertex(const Problem& pb, DiscreteMethod method, double T,
                     const std::function<void(const Tracked&, const std::string&)>& visit) {
  const std::vector<Tracked>& Z = pb.closed;
  const std::size_t r = Z.size();
  if (method == DiscreteMethod::Euler) {
    for (std::size_t i = 0; i < r; ++i) visit(Z[i], pb.vertex_word + " " + std::to_string(i + 1));
    return;
  }
  const Eigen::Index n = pb.P.rows();
  const Tracked I = exact(Mat::Identity(n, n));
  const Scalar h2{0.5 * T, 0.0}, h{T, 0.0}, two{2.0, 0.0};
  const Scalar sixth{1.0 / 6.0, kU / 6.0};  // fl(1/6): one rounding
  for (std::size_t i1 = 0; i1 < r; ++i1) {
    const Tracked& k1 = Z[i1];
    const Tracked e2 = add(I, scale(h2, k1));
    for (std::size_t i2 = 0; i2 < r; ++i2) {
      const Tracked k2 = mul(Z[i2], e2);
      const Tracked e3 = add(I, scale(h2, k2));
      const Tracked s12 = add(k1, scale(two, k2));
      for (std::size_t i3 = 0; i3 < r; ++i3) {
        const Tracked k3 = mul(Z[i3], e3);
        const Tracked e4 = add(I, scale(h, k3));
        const Tracked s123 = add(s12, scale(two, k3));
        for (std::size_t i4 = 0; i4 < r; ++i4) {
          const Tracked N = scale(sixth, add(s123, mul(Z[i4], e4)));
          visit(N, "tuple (" + std::to_string(i1 + 1) + "," + std::to_string(i2 + 1) + "," + std::to_string(i3 + 1) +
                       "," + std::to_string(i4 + 1) + ")");
        }
      }
    }
  }
}

long vertex_count(const Problem& pb, DiscreteMethod method) {
  const long r = static_cast<long>(pb.closed.size());
  return method == DiscreteMethod::Euler ? r : r * r * r * r;
}

/// The computed best c at T (min over the vertices of the max over σ), with each vertex's σ.
struct Search {
  double c = kInf;
  std::vector<double> sigma;
};
Search search_at(const Problem& pb, DiscreteMethod method, double T) {
  Search s;
  for_each_vertex(pb, method, T, [&](const Tracked& N, const std::string& name) {
    const Best b = best_rate(pb, make_pieces(pb, N, T, name), T);
    s.c = std::min(s.c, b.c);
    s.sigma.push_back(b.sigma);
  });
  return s;
}

/// Proves every vertex block at (T, c, σ_i) and fills the certificate's blocks and margin.
bool prove_at(const Problem& pb, DiscreteMethod method, double T, double c, const std::vector<double>& sigma,
              double margin_factor, SamplePeriodCertificate& out) {
  out.margin = kInf;
  out.proof_bound = 0.0;
  out.blocks.clear();
  bool ok = true;
  std::size_t k = 0;
  for_each_vertex(pb, method, T, [&](const Tracked& N, const std::string& name) {
    const Pieces pc = make_pieces(pb, N, T, name);
    const BlockCheck bc = check_negative_definite(name, vertex_block(pb, pc, T, c, sigma[k++]));
    const double m = std::isnan(bc.lambda_max) ? -kInf : -bc.lambda_max;
    ok = ok && bc.proved && m >= margin_factor * bc.proof_bound;
    out.margin = std::min(out.margin, m);
    out.proof_bound = std::max(out.proof_bound, bc.proof_bound);
    // Keep the 20 worst blocks (largest λ_max, NaN first) for the report.
    out.blocks.push_back(bc);
    auto worse = [](const BlockCheck& a, const BlockCheck& b) {
      if (std::isnan(a.lambda_max) != std::isnan(b.lambda_max)) return std::isnan(a.lambda_max);
      return a.lambda_max > b.lambda_max;
    };
    std::sort(out.blocks.begin(), out.blocks.end(), worse);
    if (out.blocks.size() > 20) out.blocks.pop_back();
  });
  return ok && out.margin >= margin_factor * out.proof_bound;
}

bool model_gives_vertices(const Problem& pb) { return pb.model.jacobian_vertices_from == Provenance::Given; }

/// What the discrete certificate covers: the continuous guarantee's conditions (measured
/// premises; β* >= β_req; the Jacobian box's domain), which hold at the samples as they hold in
/// continuous time, and for RK4 at the stage points too.
void state_coverage(const Problem& pb, DiscreteMethod method, SamplePeriodCertificate& out) {
  const Certificate& cont = pb.continuous;
  const std::string stage = method == DiscreteMethod::Rk4 ? " and the RK4 stage points" : "";
  const std::string err = "||e_{k+1}||_P <= " + fmt(out.rho, 6) + " ||e_k||_P + ||d_k||_P";
  if (out.verdict != Verdict::Verified) {
    out.covers_observer = false;
    out.guarantee = "nothing is proved at this sample period";
    return;
  }
  if (cont.verdict != Verdict::Verified) {
    out.covers_observer = false;
    out.guarantee = "the discrete error map contracts (" + err + "), but the continuous design is " +
                    to_string(cont.verdict) + ", so what it covers is not claimed";
    return;
  }
  switch (pb.info.coverage) {
    case ObserverCoverage::MeasuredPremises:
      out.covers_observer = cont.covers_observer;
      out.guarantee = cont.covers_observer
                          ? std::string("the premises are measured (") +
                                (method == DiscreteMethod::Rk4 ? "the held output fixes them at every stage"
                                                               : "z^ = z at the samples") +
                                "), so the discrete map covers the observer: " + err
                          : "certifies the discrete local error dynamics e_{k+1} = M(z^) e_k only: the premises depend "
                            "on unmeasured states and their mismatch is not covered (as for the continuous nominal "
                            "condition)";
      break;
    case ObserverCoverage::BetaBound:
      out.covers_observer = cont.covers_observer;
      out.guarantee = std::string(!cont.covers_observer       ? "the observer is NOT proved: "
                                  : cont.assumptions.empty() ? "the observer is proved at the samples: "
                                                             : "the observer is proved at the samples, assuming what the "
                                                               "continuous guarantee assumes: ") +
                      "the discrete map contracts for every mismatch with ||Delta_k|| <= " +
                      (pb.beta < pb.gains.beta ? "beta_req = " : "beta* = ") + fmt(pb.beta, 6) +
                      " ||e_k|| (S-procedure, multiplier T sigma), " + err + "; continuous: " + cont.guarantee;
      break;
    case ObserverCoverage::JacobianBox:
      out.covers_observer = cont.covers_observer;
      out.guarantee = std::string(model_gives_vertices(pb) ? "with the given Jacobian vertices covering"
                                                           : "the certified Jacobian box covers") +
                      " f(x) - f(x^) on the domain: the observer is proved at the samples, " + err + ", while x_k, x^_k" +
                      stage + " stay in the domain the box was built on";
      break;
  }
  // The sampled guarantee rests on what the continuous one rests on.
  if (out.covers_observer) out.assumptions = cont.assumptions;
}

std::string defect_note(DiscreteMethod method, double rho) {
  const std::string ball = rho < 1.0 ? "sup ||d||_P / " + fmt(1.0 - rho, 4) : "sup ||d||_P / (1 - rho)";
  return "the plant moves between samples: d_k = x_{k+1} - Phi(x_k, u_k, C x_k) enters as an input, so the error "
         "converges to a ball of radius " + ball + " in the P-norm, not to zero (d_k = O(T^2) for " +
         (method == DiscreteMethod::Euler ? std::string("Euler")
                                          : std::string("RK4 too: the output held over the period limits it")) +
         "; it includes the input's change within the period unless the plant's input is held as well, and the "
         "rounding of the implementation)";
}

}  // namespace

SamplePeriodCertificate certify_sample_period(const TSModel& model, const GainsFile& gains, double T,
                                              const SamplePeriodSettings& settings) {
  settings.validate();
  validate_sample_time(T, "sample_time");
  const Problem pb = make_problem(model, gains, settings.other_model);
  SamplePeriodCertificate out;
  out.sample_time = T;
  out.method = settings.method;
  out.vertices = vertex_count(pb, settings.method);
  out.defect_note = defect_note(settings.method, kNaN);
  const std::string what = std::string(to_string(settings.method)) + " map at T = " + fmt(T, 6) + " s";
  if (settings.method == DiscreteMethod::Rk4 && pb.mismatch) {
    out.message = "inconclusive: not covered - RK4 with the " + gains.condition +
                  " condition (the mismatch enters each of the four stages, and the S-procedure over them is not "
                  "implemented); use --method euler";
    state_coverage(pb, settings.method, out);
    return out;
  }
  if (out.vertices > settings.max_rk4_tuples) {
    out.message = "inconclusive: not covered - RK4 needs " + std::to_string(out.vertices) + " stage tuples (r^4), more than " +
                  std::to_string(settings.max_rk4_tuples) + "; use --method euler";
    state_coverage(pb, settings.method, out);
    return out;
  }
  const Search s = search_at(pb, settings.method, T);
  out.rho_best = std::sqrt(std::max(0.0, 1.0 - T * s.c));
  if (!(s.c > 0.0)) {
    out.message = "inconclusive: the " + what + " does not contract in the design's P (computed best rho = " +
                  (std::isfinite(s.c) ? fmt(std::sqrt(std::max(0.0, 1.0 - T * s.c)), 6) : std::string("n/a")) +
                  " >= 1); a shorter period may (see max_sample_time)";
    state_coverage(pb, settings.method, out);
    return out;
  }
  // Prove the best rate the margin allows; fall back to slower rates, then to strict contraction.
  for (const double fraction : {settings.rate_fraction, 0.9, 0.5, 0.0}) {
    const double c = fraction * s.c;
    if (prove_at(pb, settings.method, T, c, s.sigma, settings.margin_factor, out)) {
      out.verdict = Verdict::Verified;
      out.rho = c > 0.0 ? std::sqrt(std::max(0.0, 1.0 - T * c)) : 1.0;
      out.decay_rate = c > 0.0 ? -std::log(out.rho) / T : 0.0;
      out.message = "verified: all " + std::to_string(out.vertices) + " vertex maps of the " + what +
                    " proved contracting in the design's P by a rounding-aware Cholesky test (Rump 2006): " +
                    (c > 0.0 ? "rho = " + fmt(out.rho, 8) + " per sample (decay rate " + fmt(out.decay_rate, 4) +
                                   " 1/s against the continuous alpha = " + fmt(gains.alpha, 4) + ")"
                             : std::string("rho < 1 (strict contraction, rate not quantified)")) +
                    "; margin " + fmt(out.margin, 3) + " >= " + fmt(settings.margin_factor, 3) + " x proof bound " +
                    fmt(out.proof_bound, 3);
      break;
    }
  }
  if (out.verdict != Verdict::Verified) {
    const BlockCheck& w = out.blocks.front();
    out.message = "inconclusive: the " + what + " contracts numerically (best rho = " + fmt(out.rho_best, 8) +
                  ") but block '" + w.name + "' is not proved beyond rounding (lambda_max " + fmt(w.lambda_max, 3) +
                  ", rounding bound " + fmt(w.proof_bound, 3) + ")";
  }
  out.defect_note = defect_note(settings.method, out.rho);
  state_coverage(pb, settings.method, out);
  return out;
}

MaxSampleTime max_sample_time(const TSModel& model, const GainsFile& gains, const SamplePeriodSettings& settings) {
  settings.validate();
  const Problem pb = make_problem(model, gains, settings.other_model);
  MaxSampleTime out;
  out.method = settings.method;
  const DiscreteMethod method = settings.method;
  const long tuples = vertex_count(pb, method);
  if (method == DiscreteMethod::Rk4 && pb.mismatch) {
    out.message = "not covered: RK4 with the " + gains.condition + " condition";
    return out;
  }
  if (method == DiscreteMethod::Rk4 && tuples > settings.max_rk4_search_tuples) {
    out.message = "not computed: RK4's bisection would evaluate " + std::to_string(tuples) +
                  " stage tuples per trial period; certify one period with --sample-time";
    return out;
  }
  // First guess: the Euler boundary of the nominal part, min_i 1/λ_max(Q_i, −L_i) (the
  // generalised eigenvalue of docs/design.md §12); the bracket below corrects it either way.
  double T0 = kInf;
  for (std::size_t i = 0; i < pb.closed.size(); ++i) {
    const Pieces pc = make_pieces(pb, pb.closed[i], 0.0, "");
    const Eigen::LLT<Mat> ch(-pc.L.v);
    if (ch.info() != Eigen::Success) {
      T0 = 1e-3;  // −L_i is not positive definite: no guess; the search decides
      break;
    }
    const Mat R = ch.matrixL();
    const Mat Y = R.triangularView<Eigen::Lower>().solve(R.triangularView<Eigen::Lower>().solve(pc.Q.v).transpose());
    const double lmax = Eigen::SelfAdjointEigenSolver<Mat>(0.5 * (Y + Y.transpose()), Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
    if (lmax > 0.0) T0 = std::min(T0, 1.0 / lmax);
  }
  if (!std::isfinite(T0)) T0 = 1.0;
  auto contracts = [&](double T) {
    ++out.trials;
    return search_at(pb, method, T).c > 0.0;
  };
  double lo = 0.0, hi = 0.0;
  if (contracts(T0)) {
    lo = T0;
    hi = 2.0 * T0;
    while (contracts(hi)) {
      lo = hi;
      hi *= 2.0;
      if (hi > 1e6) {
        out.message = "the discrete map contracts at every period tried (up to 1e6 s)";
        return out;
      }
    }
  } else {
    hi = T0;
    lo = 0.5 * T0;
    while (!contracts(lo)) {
      hi = lo;
      lo *= 0.5;
      if (lo < 1e-12) {
        out.message = "inconclusive: the discrete error map does not contract in the design's P at any period tried "
                      "(down to 1e-12 s)";
        return out;
      }
    }
  }
  while (hi / lo - 1.0 > settings.relative_precision) {
    const double mid = std::sqrt(lo * hi);
    (contracts(mid) ? lo : hi) = mid;
  }
  out.boundary_estimate = hi;
  // Prove strict contraction (c = 0) just below the boundary, backing off until rounding allows.
  for (const double back : {0.0, 1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 0.5, 0.9}) {
    const double T = lo * (1.0 - back);
    const Search s = search_at(pb, method, T);
    SamplePeriodCertificate cert;
    if (s.c > 0.0 && prove_at(pb, method, T, 0.0, s.sigma, settings.margin_factor, cert)) {
      out.verdict = Verdict::Verified;
      out.max_sample_time = T;
      out.interval = method == DiscreteMethod::Euler;
      out.message = "verified: the " + std::string(to_string(method)) + " error map is proved to contract at T = " +
                    fmt(T, 6) + " s" +
                    (out.interval ? std::string(" and therefore at every shorter period")
                                  : std::string(" (RK4: proved at this period; a shorter one is certified on its own)")) +
                    "; the computed boundary is " + fmt(hi, 6) + " s";
      return out;
    }
  }
  out.message = "inconclusive: the error map contracts numerically below T = " + fmt(hi, 6) +
                " s, but no period was proved beyond rounding";
  return out;
}

DefectEnvelope check_defect_envelope(const DiscreteObserver& observer, const Mat& P, double rho,
                                     const std::vector<Vec>& x, const std::vector<Vec>& xhat, const std::vector<Vec>& u,
                                     const std::vector<Vec>& y) {
  const std::size_t N = x.size();
  if (xhat.size() != N || u.size() != N || y.size() != N)
    throw std::invalid_argument("check_defect_envelope: x, xhat, u, y have different sample counts");
  if (!(rho >= 0.0 && rho < 1.0)) throw std::invalid_argument("check_defect_envelope: rho must be in [0, 1)");
  const Mat Ps = 0.5 * (P + P.transpose());
  const double lmax = Eigen::SelfAdjointEigenSolver<Mat>(Ps, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
  auto pnorm = [&](const Vec& v) { return std::sqrt(std::max(0.0, v.dot(Ps * v))); };
  const double n = static_cast<double>(observer.observer().model().n());
  DefectEnvelope out;
  out.samples = static_cast<int>(N);
  if (N == 0) return out;
  double bound = pnorm(x[0] - xhat[0]);
  for (std::size_t k = 0; k + 1 < N; ++k) {
    const Vec d = x[k + 1] - observer.step(x[k], u[k], y[k]);
    const double dk = pnorm(d);
    out.max_defect = std::max(out.max_defect, dk);
    // Rounding of the two floating-point map evaluations behind e_{k+1} (at x_k and x̂_k): a
    // generous 1e3·n·u per unit of the values involved, in the P-norm.
    const double delta = 1e3 * n * kU * std::sqrt(lmax) *
                         (x[k].lpNorm<Eigen::Infinity>() + xhat[k].lpNorm<Eigen::Infinity>() +
                          x[k + 1].lpNorm<Eigen::Infinity>() + 1.0);
    bound = rho * bound + dk + delta;
    const double ek = pnorm(x[k + 1] - xhat[k + 1]);
    if (bound > 0.0) out.worst_ratio = std::max(out.worst_ratio, ek / bound);
  }
  out.final_error = pnorm(x[N - 1] - xhat[N - 1]);
  out.ball_radius = out.max_defect / (1.0 - rho);
  return out;
}

}  // namespace tsobs::verify
