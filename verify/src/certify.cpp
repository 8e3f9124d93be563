// Solver-independent certification of a gains file (docs/design.md §6.1–6.3).
//
// What is proved. Let P̃ = fl((P + Pᵀ)/2) (exactly symmetric: fl(a + b) is commutative) and let
// G_i be the gains exactly as stored. Every block of the recorded condition is rebuilt in double
// precision from the model data, P̃ and G_i (W_i = P̃ G_i is formed here, never read), and for
// each block M we prove that the EXACT real matrix M(P̃, G_i, A_i, C, α, β) — the one the
// condition's theorem talks about — is negative definite:
//   1. an a-priori entrywise bound R ≥ |M_exact − fl(M)| is carried through every product and
//      sum (standard model of floating-point arithmetic, Higham 2002 §2.2 and §3.5), and
//      ‖M_exact − fl(M)‖₂ ≤ ‖R‖_F;
//   2. prove_positive_definite(−fl(M), ‖R‖_F) runs a floating-point Cholesky of −fl(M) − c I with
//      Rump's shift c (S. M. Rump, "Verification of positive definiteness", BIT Numerical
//      Mathematics 46 (2006) 433–452) enlarged by ‖R‖_F.
// P̃ is only the Lyapunov certificate: the observer uses the G_i alone, so replacing P by its
// symmetric part is legitimate (V = eᵀP̃e).
//
// This file must never include anything from synth/ (docs/design.md §9).

#include "tsobs/verify/certify.hpp"

#include "tracked.hpp"
#include "tsobs/model/sector_model.hpp"
#include "tsobs/model/condition.hpp"
#include "tsobs/model/format.hpp"

#include "tsobs/model/detectability.hpp"
#include "tsobs/model/model_file.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

namespace tsobs::verify {

using namespace detail;  // Tracked arithmetic, its constants and Rump's test (tracked.hpp)

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::Verified: return "verified";
    case Verdict::Infeasible: return "infeasible";
    case Verdict::Inconclusive: return "inconclusive";
  }
  return "unknown";
}

void CertifySettings::validate() const {
  if (random_combinations < 0)
    throw std::invalid_argument("random_combinations must be >= 0, got " + std::to_string(random_combinations));
  if (!std::isfinite(margin_factor) || margin_factor < 1.0)
    throw std::invalid_argument("margin_factor must be finite and >= 1, got " + fmt(margin_factor, 3));
}

// ---------------------------------------------------------------------------------------------
// Infeasibility certificates.
//
// If P ≻ 0, W_i satisfied He(P A_i − W_i C) + 2αP ⪯ −εI with ε > 0 and the Z_i were exact
// (Z_i ⪰ 0, C Z_i = 0, S := Σ_i (A_i Z_i + Z_i A_iᵀ + 2α Z_i) ⪰ 0), then
//   −ε Σ tr Z_i >= Σ tr((He(P A_i − W_i C) + 2αP) Z_i) = tr(P S) − 2 Σ tr(W_i C Z_i) = tr(P S) >= 0,
// a contradiction. With violations at the rounding level the same argument refutes every design
// whose margin ε exceeds (tolerance × the sizes of P and W_i) / Σ tr Z_i.
// Tolerance (stated in the result): τ = 64·n·u·Σ_i (2‖A_i‖_F + 2|α| + ‖C‖_F)·‖Z_i‖_F — the
// rounding of forming A_i Z_i, C Z_i and the sum, and of the eigenvalue solver (backward stable,
// error ~ n u ‖·‖), with a factor 64 of slack; each Z_i may have eigenvalues down to
// −64·n·u·‖Z_i‖_F.
// ---------------------------------------------------------------------------------------------
CertificateCheck check_infeasibility_certificate(const std::vector<Mat>& A, const Mat& C,
                                                 const InfeasibilityCertificate& cert) {
  CertificateCheck out;
  if (A.empty()) throw std::invalid_argument("check_infeasibility_certificate: A is empty");
  const Eigen::Index n = A[0].rows();
  for (std::size_t i = 0; i < A.size(); ++i)
    if (A[i].rows() != n || A[i].cols() != n)
      throw std::invalid_argument("check_infeasibility_certificate: A[" + std::to_string(i) + "] is " +
                                  std::to_string(A[i].rows()) + "x" + std::to_string(A[i].cols()) +
                                  ", expected " + std::to_string(n) + "x" + std::to_string(n));
  if (C.cols() != n)
    throw std::invalid_argument("check_infeasibility_certificate: C has " + std::to_string(C.cols()) +
                                " columns, the model has " + std::to_string(n) + " states");
  if (cert.Z.size() != A.size()) {
    out.message = "certificate has " + std::to_string(cert.Z.size()) + " matrices Z_i, expected " +
                  std::to_string(A.size()) + " (one per rule or vertex)";
    return out;
  }
  if (!std::isfinite(cert.alpha) || cert.alpha < 0.0) {
    out.message = "certificate alpha must be finite and >= 0, got " + fmt(cert.alpha, 3);
    return out;
  }
  double scale = 0.0, trace = 0.0, zsum = 0.0;
  for (std::size_t i = 0; i < A.size(); ++i) {
    const Mat& Z = cert.Z[i];
    if (Z.rows() != n || Z.cols() != n || !Z.allFinite()) {
      out.message = "Z[" + std::to_string(i) + "] is not a finite " + std::to_string(n) + "x" + std::to_string(n) + " matrix";
      return out;
    }
    scale += (2.0 * A[i].norm() + 2.0 * cert.alpha + C.norm()) * Z.norm();
    trace += Z.trace();
    zsum += Z.norm();
  }
  const double nu = 64.0 * static_cast<double>(n) * kU;
  out.tolerance = nu * scale;
  out.min_eig_Z = std::numeric_limits<double>::infinity();
  Mat S = Mat::Zero(n, n);
  for (std::size_t i = 0; i < A.size(); ++i) {
    const Mat& Z = cert.Z[i];
    const double zn = Z.norm();
    if ((Z - Z.transpose()).cwiseAbs().maxCoeff() > nu * zn) {
      out.message = "Z[" + std::to_string(i) + "] is not symmetric";
      return out;
    }
    const Mat Zs = 0.5 * (Z + Z.transpose());
    const double ez = Eigen::SelfAdjointEigenSolver<Mat>(Zs, Eigen::EigenvaluesOnly).eigenvalues()(0);
    out.min_eig_Z = std::min(out.min_eig_Z, ez);
    if (ez < -nu * zn) {
      out.message = "Z[" + std::to_string(i) + "] has eigenvalue " + fmt(ez, 3) + " < 0 (tolerance " + fmt(nu * zn, 3) + ")";
      return out;
    }
    out.max_CZ = std::max(out.max_CZ, (C * Zs).cwiseAbs().maxCoeff());
    S += A[i] * Zs + Zs * A[i].transpose() + 2.0 * cert.alpha * Zs;
  }
  if (!(trace > nu * zsum) || zsum == 0.0) {
    out.message = "certificate is zero (sum of tr Z_i = " + fmt(trace, 3) + ")";
    return out;
  }
  if (out.max_CZ > out.tolerance) {
    out.message = "C Z_i != 0: max |C Z_i| = " + fmt(out.max_CZ, 3) + " > tolerance " + fmt(out.tolerance, 3);
    return out;
  }
  const Mat Ss = 0.5 * (S + S.transpose());
  out.min_eig_sum = Eigen::SelfAdjointEigenSolver<Mat>(Ss, Eigen::EigenvaluesOnly).eigenvalues()(0);
  if (out.min_eig_sum < -out.tolerance) {
    out.message = "sum_i (A_i Z_i + Z_i A_i' + 2 alpha Z_i) has eigenvalue " + fmt(out.min_eig_sum, 3) +
                  " < 0 (tolerance " + fmt(out.tolerance, 3) + ")";
    return out;
  }
  out.valid = true;
  out.message = "certificate valid: Z_i >= 0 (min eig " + fmt(out.min_eig_Z, 3) + "), max |C Z_i| = " + fmt(out.max_CZ, 3) +
                ", min eig of the sum = " + fmt(out.min_eig_sum, 3) + ", tolerance " + fmt(out.tolerance, 3) +
                " (64 n u sum_i (2|A_i| + 2 alpha + |C|)|Z_i|, Frobenius norms)";
  return out;
}

// ---------------------------------------------------------------------------------------------
// certify()
// ---------------------------------------------------------------------------------------------
namespace {

/// The gains file's condition (a bad input, not a verdict, when it names none).
const ConditionInfo& parse_cond(const std::string& s) {
  try {
    return condition_info(parse_condition(s));
  } catch (const std::invalid_argument& e) {
    throw GainsFileError(std::string("condition: ") + e.what());
  }
}

struct BuiltBlock {
  std::string name;
  Tracked m;
};

double max_real_eig(const Mat& M) {
  if (!M.allFinite()) return kNaN;
  Eigen::EigenSolver<Mat> es(M, false);
  if (es.info() != Eigen::Success) return kNaN;
  return es.eigenvalues().real().maxCoeff();
}

}  // namespace

std::string Certificate::headline() const {
  if (!covers_observer) return "NOT proved";
  if (assumptions.empty()) return "PROVED";
  std::string s = "proved, assuming ";
  for (std::size_t i = 0; i < assumptions.size(); ++i) s += (i ? "; " : "") + assumptions[i];
  return s;
}

Certificate certify(const TSModel& model, const GainsFile& gains, const CertifySettings& settings) {
  settings.validate();
  model.validate();

  // --- does the gains file belong to this model? (bad input, not a verdict)
  if (!gains.model_fingerprint.empty() && !settings.other_model) {
    const std::string fp = model_fingerprint(model);
    if (fp != gains.model_fingerprint)
      throw GainsFileError("model_fingerprint: the gains file was designed for model " + gains.model_fingerprint +
                           " ('" + gains.model_name + "'), this model is " + fp + " ('" + model.name + "')");
  }
  gains.validate(model.n(), model.p(), model.rules());
  const ConditionInfo& info = parse_cond(gains.condition);
  const Condition cond = info.id;
  const int n = model.n();

  // The system matrices of the condition's blocks and the gain used with each.
  std::vector<Mat> sys;
  std::string what;
  if (info.on_jacobian_vertices) {
    if (model.jacobian_vertices.empty())
      throw GainsFileError(std::string("condition: ") + info.name + " needs the model's Jacobian vertices, the model has none");
  } else {
    sys = model.A;
    what = "rule";
  }
  if (info.common_gain && (!gains.common_gain || gains.G.size() != 1))
    throw GainsFileError(std::string("G: ") + info.name + " uses one common gain, the gains file has " +
                         std::to_string(gains.G.size()) + (gains.common_gain ? "" : " per-rule") + " gains");
  if (info.on_jacobian_vertices) {
    sys = model.jacobian_vertices;
    what = "vertex";
  }
  auto gain_of = [&](std::size_t i) -> const Mat& { return gains.common_gain ? gains.G.at(0) : gains.G.at(i); };
  for (std::size_t i = 0; i < sys.size(); ++i) {
    const Mat& G = gain_of(i);
    if (sys[i].rows() != n || sys[i].cols() != n)
      throw GainsFileError("jacobian_vertices[" + std::to_string(i) + "]: not " + std::to_string(n) + "x" + std::to_string(n));
    if (G.rows() != n || G.cols() != model.p())
      throw GainsFileError("G[" + std::to_string(i) + "]: is " + std::to_string(G.rows()) + "x" + std::to_string(G.cols()) +
                           ", expected " + std::to_string(n) + "x" + std::to_string(model.p()));
  }
  if (!std::isfinite(gains.alpha) || gains.alpha < 0.0)
    throw GainsFileError("alpha: must be finite and >= 0, got " + fmt(gains.alpha, 3));
  if (info.has_beta && !(std::isfinite(gains.beta) && gains.beta > 0.0))
    throw GainsFileError("beta: the " + gains.condition + " condition needs a finite beta > 0, got " + fmt(gains.beta, 3));
  if (info.needs_mismatch && !model.mismatch)
    throw GainsFileError(std::string("condition: ") + info.name + " needs the model's mismatch H, E; the model has none");

  Certificate out;
  const Mat Psym = 0.5 * (gains.P + gains.P.transpose());  // fl((P + Pᵀ)/2), exactly symmetric
  const Tracked P = exact(Psym);
  const Tracked Cm = exact(model.C);
  const Tracked twoAlphaP = scale({2.0 * gains.alpha, 0.0}, P);  // 2α is exact

  // β² and γ = 1/β²: one and two correctly rounded operations, relative errors <= u and
  // <= γ_2 (plus η for underflow); enlarged to 2u and 3u to cover dividing by (1 − u).
  const double b2 = gains.beta * gains.beta;
  const Scalar beta2{b2, 2.0 * kU * b2 + kEta};
  const double g = 1.0 / b2;
  const Scalar gam{g, 3.0 * kU * g + kEta};

  std::vector<BuiltBlock> built;
  for (std::size_t i = 0; i < sys.size(); ++i) {
    const Tracked PA = mul(P, exact(sys[i]));
    const Tracked W = mul(P, exact(gain_of(i)));           // W_i = P̃ G_i, formed here
    const Tracked S = add(PA, mul(W, Cm), -1.0);           // P̃ A_i − W_i C
    Tracked m11 = add(add(S, transpose(S)), twoAlphaP);    // He(·) + 2αP̃
    const std::string name = what + " " + std::to_string(i + 1);
    switch (cond) {
      case Condition::Nominal:
      case Condition::Dmvt:
        built.push_back({name, m11});
        break;
      case Condition::Lipschitz: {
        // [He + 2αP + I, P; P, −γI], γ = 1/β² (paper Eq 34).
        m11 = add(m11, exact(Mat::Identity(n, n)));
        const Tracked m22 = scale(gam, exact(-Mat::Identity(n, n)));
        built.push_back({name, block2x2(m11, P, P, m22)});
        break;
      }
      case Condition::Structured: {
        // [He + 2αP + β²EᵀE, P H; HᵀP, −I].
        const Tracked E = exact(model.mismatch->E);
        m11 = add(m11, scale(beta2, mul(transpose(E), E)));
        const Tracked PH = mul(P, exact(model.mismatch->H));
        const Eigen::Index q = model.mismatch->H.cols();
        built.push_back({name, block2x2(m11, PH, transpose(PH), exact(-Mat::Identity(q, q)))});
        break;
      }
    }
  }
  built.push_back({"P > 0", exact(-Psym)});

  // --- prove every block negative definite
  out.margin = std::numeric_limits<double>::infinity();
  out.proof_bound = 0.0;
  const BlockCheck* worst = nullptr;
  bool all_proved = true;
  bool stopped_early = false;  // verdict_only: a block failed, the rest were not checked
  for (const BuiltBlock& b : built) {
    out.blocks.push_back(check_negative_definite(b.name, b.m));
    const BlockCheck& bc = out.blocks.back();
    if (settings.verdict_only && !(bc.proved && -bc.lambda_max >= settings.margin_factor * bc.proof_bound)) {
      stopped_early = true;  // this block alone keeps the verdict from "verified" (below)
      break;
    }
  }
  bool all_beyond = !stopped_early;  // every block's own −λ_max beyond margin_factor × its own proof bound
  for (const BlockCheck& bc : out.blocks) {
    // A non-finite block counts as margin −∞.
    const double m = std::isnan(bc.lambda_max) ? -std::numeric_limits<double>::infinity() : -bc.lambda_max;
    all_beyond = all_beyond && m >= settings.margin_factor * bc.proof_bound;
    // The margin reported is the condition's (the rule/vertex blocks'): λ_min(P) >= 1 under the
    // normalisation P ⪰ I says nothing about the design, so "P > 0" is proved but not counted.
    if (bc.name == "P > 0") {
      out.proof_bound = std::max(out.proof_bound, bc.proof_bound);
      all_proved = all_proved && bc.proved;
      continue;
    }
    if (worst == nullptr || m < out.margin) {
      out.margin = m;
      worst = &bc;
    }
    out.proof_bound = std::max(out.proof_bound, bc.proof_bound);
    all_proved = all_proved && bc.proved;
  }

  // --- eigenvalues of the error dynamics (docs/design.md §6.2)
  const std::size_t r = sys.size();
  std::vector<Mat> closed(r);
  out.max_real_eig_rules = -std::numeric_limits<double>::infinity();
  if (settings.verdict_only) out.max_real_eig_rules = kNaN;
  for (std::size_t i = 0; i < r && !settings.verdict_only; ++i) {
    closed[i] = sys[i] - gain_of(i) * model.C;
    out.max_real_eig_rules = std::max(out.max_real_eig_rules, max_real_eig(closed[i]));
  }
  out.max_real_eig_combinations = out.max_real_eig_rules;
  if (r > 1 && settings.random_combinations > 0 && !settings.verdict_only) {
    std::mt19937_64 rng(settings.seed);
    std::exponential_distribution<double> expo(1.0);  // normalised exponentials: uniform on the simplex
    out.max_real_eig_combinations = -std::numeric_limits<double>::infinity();
    for (int k = 0; k < settings.random_combinations; ++k) {
      Vec h(static_cast<Eigen::Index>(r));
      for (std::size_t i = 0; i < r; ++i) h(static_cast<Eigen::Index>(i)) = expo(rng);
      h /= h.sum();
      Mat Mk = Mat::Zero(n, n);
      for (std::size_t i = 0; i < r; ++i) Mk += h(static_cast<Eigen::Index>(i)) * closed[i];
      out.max_real_eig_combinations = std::max(out.max_real_eig_combinations, max_real_eig(Mk));
    }
  }
  const std::string eig_note = settings.verdict_only ? std::string() : "; max Re eig(A_i - G_i C) = " + fmt(out.max_real_eig_rules, 3) +
                               " over the " + (info.on_jacobian_vertices ? std::string("vertices") : std::string("rules")) + ", " + fmt(out.max_real_eig_combinations, 3) + " over " +
                               std::to_string(settings.random_combinations) + " random convex combinations";

  // --- verdict (docs/design.md §6.3)
  const bool beyond_rounding = all_beyond && out.margin >= settings.margin_factor * out.proof_bound;
  if (all_proved && beyond_rounding) {
    out.verdict = Verdict::Verified;
    out.message = "verified: all " + std::to_string(out.blocks.size()) + " blocks of the " + gains.condition +
                  " condition (alpha = " + fmt(gains.alpha, 10) +
                  ") proved negative definite by a rounding-aware Cholesky test (Rump 2006); margin " +
                  fmt(out.margin, 3) + " >= " + fmt(settings.margin_factor, 3) + " x proof bound " + fmt(out.proof_bound, 3) +
                  eig_note;
    // The LMIs imply Re eig(A_i − G_i C) < −α; a computed violation beyond eigenvalue rounding
    // would mean an inconsistency worth flagging (non-normal matrices can have larger errors).
    if (out.max_real_eig_rules > -gains.alpha + 1e-6 * (1.0 + std::abs(gains.alpha)))
      out.message += " (warning: the eigenvalues exceed -alpha although the LMIs imply Re eig < -alpha)";
  } else {
    // Why not verified: the worst block.
    std::string why;
    const BlockCheck* failed = nullptr;  // the unproved block with the largest λ_max (NaN first)
    for (const BlockCheck& bc : out.blocks)
      if (!bc.proved && (failed == nullptr || std::isnan(bc.lambda_max) ||
                         (!std::isnan(failed->lambda_max) && bc.lambda_max > failed->lambda_max)))
        failed = &bc;
    if (failed != nullptr) {
      if (std::isnan(failed->lambda_max))
        why = "block '" + failed->name + "' has non-finite entries";
      else if (failed->lambda_max >= 0.0)
        why = "block '" + failed->name + "' is not negative definite: lambda_max = " + fmt(failed->lambda_max, 3) +
              " >= 0";
      else
        why = "block '" + failed->name + "' has lambda_max = " + fmt(failed->lambda_max, 3) +
              " but the margin is within the rounding bound " + fmt(failed->proof_bound, 3) + " (short by " +
              fmt(failed->proof_bound + failed->lambda_max, 3) + ")";
    } else {
      why = "every block proved negative definite, but the margin " + fmt(out.margin, 3) + " (block '" +
            (worst ? worst->name : std::string("?")) + "') is below " + fmt(settings.margin_factor, 3) +
            " x the proof bound " + fmt(out.proof_bound, 3) + " (short by " +
            fmt(settings.margin_factor * out.proof_bound - out.margin, 3) + ")";
    }
    // Infeasible only with a re-checked dual certificate.
    DetectabilitySettings ds;
    ds.alpha = gains.alpha;
    std::string cert_note;
    DetectabilityReport rep;
    if (settings.seek_infeasibility) {
      try {
        rep = info.on_jacobian_vertices ? analyze_detectability(sys, model.C, model.states, model.outputs, ds)
                                        : analyze_detectability(model, ds);
      } catch (const std::exception& e) {
        cert_note = "; the detectability analysis failed (" + std::string(e.what()) + "), so no certificate was sought";
      }
    }
    if (rep.certificate) {
      const CertificateCheck chk = check_infeasibility_certificate(sys, model.C, *rep.certificate);
      if (chk.valid) {
        out.verdict = Verdict::Infeasible;
        out.message = "infeasible: no common-P design exists for the " + gains.condition + " condition with alpha = " +
                      fmt(gains.alpha, 10) + " (" + rep.certificate->reason + "); " + chk.message + "; " + why + eig_note;
      } else {
        cert_note = "; the detectability analysis proposed a certificate of infeasibility but it did not re-check (" +
                    chk.message + ")";
      }
    }
    if (out.verdict != Verdict::Infeasible) {
      out.verdict = Verdict::Inconclusive;
      out.message = "inconclusive: " + why + cert_note + eig_note;
    }
  }

  // --- what the proof covers (docs/design.md §3 notes, §5)
  if (out.verdict != Verdict::Verified) {
    out.covers_observer = false;
    out.guarantee = "nothing is proved: the verdict is " + std::string(to_string(out.verdict));
    return out;
  }
  const std::string domain_note =
      model.domain ? "; valid while the trajectory (plant and estimate) stays in the design domain, where the bound holds"
                   : "";
  switch (info.coverage) {
    case ObserverCoverage::MeasuredPremises:
      if (model.premises_measured()) {
        out.covers_observer = true;
        if (!model.domain && !model.premises.empty())
          out.assumptions.push_back("the premises stay within their given ranges (the model has no domain to check them on)");
        out.guarantee = "the premises are measured (z^ = z), so the LMI covers the observer: the error decays at least as "
                        "fast as exp(-" + fmt(gains.alpha, 3) + " t) in the P-norm";
      } else {
        out.covers_observer = false;
        out.guarantee = "the LMI certifies the local error dynamics; the premises depend on unmeasured states, so the "
                        "observer is not proved - use lipschitz, structured or dmvt";
      }
      break;
    case ObserverCoverage::BetaBound: {
      // The required β the proof may use. Proved: the gains file's record (tsobs's certified
      // bound at design time) and, for lipschitz, the model's own closed form when tsobs computed
      // it (the FJRM's), whichever is larger; for structured the model's β_s when computed.
      // Given: the model file's beta_required / mismatch.beta — a number tsobs could not
      // contradict (the design refuses one it can), used only as a named assumption.
      const bool lip = cond == Condition::Lipschitz;
      double proved = lip && !settings.other_model ? gains.beta_required : std::nan("");
      std::string src = "gains file";
      const std::optional<double>& model_req = lip ? model.beta_required_upper : model.beta_required_structured;
      const Provenance from = lip ? model.beta_required_upper_from : model.beta_required_structured_from;
      if (model_req && from == Provenance::Computed && (std::isnan(proved) || *model_req > proved)) {
        proved = *model_req;
        src = lip ? "model, closed form" : "model, structured bound";
      }
      if (lip && model.sector && std::isfinite(model.sector->beta_upper) &&
          (std::isnan(proved) || model.sector->beta_upper > proved)) {
        proved = model.sector->beta_upper;
        src = "model, sector bound of the plant file";
      }
      if (!lip && std::isnan(proved) && !model_req && std::isfinite(gains.beta_required) && !settings.other_model)
        proved = gains.beta_required;
      const std::optional<double> given =
          model_req && from == Provenance::Given ? model_req : std::optional<double>{};
      const char* what = lip ? "beta_req" : "beta_s";
      const char* field = lip ? "beta_required" : "mismatch.beta";
      // The required β the guarantee compares β* with: tsobs's certified bound, or the given one
      // when only it is covered (an assumption then, as the guarantee says).
      out.beta_required = std::isfinite(proved) && gains.beta >= proved ? proved
                          : given && gains.beta >= *given               ? *given
                          : std::isfinite(proved)                       ? proved
                          : given                                       ? *given
                                                                        : kNaN;
      if (std::isfinite(proved) && gains.beta >= proved) {
        out.covers_observer = true;
        out.guarantee = "the observer is proved: tolerable beta* = " + fmt(gains.beta, 6) + " >= certified required beta = " +
                        fmt(proved, 6) + " (" + src + "), ratio beta*/beta_req = " + fmt(gains.beta / proved, 4) + domain_note;
      } else if (given && gains.beta >= *given) {
        out.covers_observer = true;
        out.assumptions.push_back(std::string(what) + " <= " + fmt(*given, 6) + " as given in the model file (" + field + ")");
        out.guarantee = "tolerable beta* = " + fmt(gains.beta, 6) + " >= " + fmt(*given, 6) + ", the " + what +
                        " the model file gives (" + field + "), which tsobs neither proved nor contradicted" +
                        (std::isfinite(proved) ? "; tsobs's own certified bound is " + fmt(proved, 6) + ", which beta* does not cover"
                                               : std::string("; tsobs has no certified bound of its own")) +
                        domain_note;
      } else if (!std::isfinite(proved) && !given) {
        out.covers_observer = false;
        out.guarantee = "tolerable beta* = " + fmt(gains.beta, 3) + ", but no certified bound of the required beta (" +
                        (lip ? "Eq 35" : "||phi|| / ||E e||") + ") is known" +
                        (model.domain ? "" : " (the model has no domain)") + ", so the observer is not shown";
      } else {
        const double req = std::isfinite(proved) ? proved : *given;
        out.covers_observer = false;
        out.guarantee = "the observer is NOT proved: tolerable beta* = " + fmt(gains.beta, 6) + " < required beta = " +
                        fmt(req, 6) + " (" + (std::isfinite(proved) ? src : std::string("as given, ") + field) +
                        "), ratio beta*/beta_req = " + fmt(gains.beta / req, 4);
      }
      break;
    }
    case ObserverCoverage::JacobianBox:
      out.covers_observer = true;
      if (model.jacobian_vertices_from == Provenance::Given)
        out.assumptions.push_back(std::string("the plant's Jacobian lies in the convex hull of the jacobian_vertices the model "
                                              "file gives, on the domain") +
                                  (model.plant && model.domain ? " (not contradicted at the sampled points)"
                                                               : " (the model has no plant or domain to check them on)"));
      out.guarantee = std::string(model.jacobian_vertices_from == Provenance::Given
                                      ? "with the given Jacobian vertices covering f(x) - f(x^) = J(xi) e on the domain"
                                      : "the certified Jacobian box covers f(x) - f(x^) = J(xi) e on the domain") +
                      ": the observer's error decays at rate " + fmt(gains.alpha, 3) +
                      " while the trajectory and the estimate stay in the domain the box was built on";
      break;
  }
  return out;
}

}  // namespace tsobs::verify
