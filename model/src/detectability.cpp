// Detectability of a T-S model (docs/design.md §2; contract in tsobs/model/detectability.hpp).
//
// Three independent pieces of linear algebra, all on orthonormal bases from SVDs / QR:
//  1. PBH per rule: rank [A_i − λI; C] at every computed eigenvalue λ of A_i.
//  2. The largest subspace V ⊆ ker C invariant under every A_i (V0 = ker C,
//     V_{k+1} = V_k ∩ ⋂_i A_i⁻¹ V_k). With one rule this is the classical unobservable
//     subspace; it is also used per rule as a cross-check of PBH (defective eigenvalues are
//     computed only to ε^(1/m), where PBH at the computed λ can miss them).
//  3. A dual certificate (Z_i) built from what 1 or 2 found, re-checked numerically before
//     it is attached.

#include "tsobs/model/detectability.hpp"
#include "tsobs/model/format.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace tsobs {
namespace {

using cd = std::complex<double>;
using CMat = Eigen::MatrixXcd;
using CVec = Eigen::VectorXcd;

constexpr double kEps = std::numeric_limits<double>::epsilon();

/// Entries of a rescaled basis vector (largest entry 1) below this are printed as 0. The
/// subspace itself is accurate to about tolerance_factor·n·ε ≈ 1e-12 relative; 1e-8 leaves
/// room for the conditioning of the null-space computation while a coupling of 1e-8 between
/// states carries no physical meaning.
constexpr double kDescriptionZero = 1e-8;

/// A mode counts as lying in V when its eigenvector is within this distance of V (unit
/// vectors): eigenvectors are accurate to rank tolerance / eigenvalue gap, far below 1e-6.
constexpr double kInSubspace = 1e-6;

/// At most this many per-rule modes are spelled out in describe_unobservable.
constexpr std::size_t kMaxModeLines = 12;

double sigma_max(const Mat& M) {
  if (M.size() == 0) return 0.0;
  Eigen::JacobiSVD<Mat> svd(M);
  return svd.singularValues()(0);
}

/// The rank tolerance of the header: max(rows, cols)·ε·scale·tolerance_factor.
double rank_tolerance(Eigen::Index rows, Eigen::Index cols, double scale, double factor) {
  return static_cast<double>(std::max(rows, cols)) * kEps * scale * factor;
}

/// Orthonormal basis of ker M; singular values <= tol count as zero. tol is given by the
/// caller because M may be all rounding (a projected residual), so its own σ_max is no scale.
Mat null_space(const Mat& M, double tol) {
  const Eigen::Index cols = M.cols();
  if (cols == 0) return Mat(0, 0);
  if (M.rows() == 0) return Mat::Identity(cols, cols);
  Eigen::JacobiSVD<Mat> svd(M, Eigen::ComputeFullV);
  const Vec& s = svd.singularValues();
  Eigen::Index rank = 0;
  for (Eigen::Index j = 0; j < s.size(); ++j)
    if (s(j) > tol) ++rank;
  return svd.matrixV().rightCols(cols - rank);
}

/// Orthonormal basis of the orthogonal complement of the columns of V (orthonormal, n × k).
Mat complement(const Mat& V, int n) {
  if (V.cols() == 0) return Mat::Identity(n, n);
  Eigen::HouseholderQR<Mat> qr(V);
  Mat Q = qr.householderQ();
  return Q.rightCols(n - V.cols());
}

/// The largest subspace of ker C invariant under every A_i, by the preimage iteration
/// V0 = ker C, V_{k+1} = {v ∈ V_k : A_i v ∈ V_k ∀i}. Writing v = V_k w, the condition is
/// (I − Π_{V_k}) A_i V_k w = 0 for every i: the null space of the stacked residuals. The
/// dimension drops at every step, so at most n steps. tol_used gets the largest tolerance.
Mat largest_invariant_in_kernel(const std::vector<const Mat*>& A, const Mat& C, double factor,
                                double& tol_used) {
  const int n = static_cast<int>(C.cols());
  Mat V;
  if (C.rows() == 0) {
    V = Mat::Identity(n, n);
  } else {
    const double tol_c = rank_tolerance(C.rows(), C.cols(), sigma_max(C), factor);
    tol_used = std::max(tol_used, tol_c);
    V = null_space(C, tol_c);
  }
  // The residuals are bounded by ‖A_i‖ and their rounding by ε‖A_i‖: scale by the data.
  double scale_a = 0.0;
  for (const Mat* Ai : A) scale_a = std::max(scale_a, sigma_max(*Ai));
  const Eigen::Index rows = static_cast<Eigen::Index>(A.size()) * n;
  while (V.cols() > 0) {
    const Eigen::Index k = V.cols();
    Mat M(rows, k);
    for (std::size_t i = 0; i < A.size(); ++i) {
      const Mat X = (*A[i]) * V;
      M.middleRows(static_cast<Eigen::Index>(i) * n, n) = X - V * (V.transpose() * X);
    }
    const double tol = rank_tolerance(rows, k, scale_a, factor);
    tol_used = std::max(tol_used, tol);
    const Mat W = null_space(M, tol);
    if (W.cols() == k) break;  // V_k is invariant: the iteration has converged
    V = V * W;                 // orthonormal: both factors are
  }
  return V;
}

/// Unit vector with its largest-magnitude entry real and positive (a real eigenvector then
/// comes out real, and the output is reproducible).
CVec normalise_phase(CVec v) {
  const double nv = v.norm();
  if (nv == 0.0) return v;
  v /= nv;
  Eigen::Index imax = 0;
  v.cwiseAbs().maxCoeff(&imax);
  const cd ph = v(imax) / std::abs(v(imax));
  v /= ph;
  return v;
}

/// Groups eigenvalues closer than tol (single linkage). Returns the groups as index lists.
std::vector<std::vector<int>> cluster(const CVec& ev, double tol) {
  const int m = static_cast<int>(ev.size());
  std::vector<int> parent(m);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (int a = 0; a < m; ++a)
    for (int b = a + 1; b < m; ++b)
      if (std::abs(ev(a) - ev(b)) <= tol) parent[find(a)] = find(b);
  std::vector<std::vector<int>> groups;
  std::vector<int> slot(m, -1);
  for (int a = 0; a < m; ++a) {
    const int r = find(a);
    if (slot[r] < 0) {
      slot[r] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[slot[r]].push_back(a);
  }
  return groups;
}

struct PbhTest {
  cd lambda;
  double tol = 0.0;
  double sigma_min = 0.0;
  CMat null;  ///< n × nullity, orthonormal
};

/// PBH at one point: SVD of [A − λI; C] (complex), rank tolerance from its own σ_max.
PbhTest pbh_at(const Mat& A, const Mat& C, cd lambda, double factor) {
  const Eigen::Index n = A.rows(), p = C.rows();
  CMat M(n + p, n);
  M.topRows(n) = A.cast<cd>();
  M.topRows(n).diagonal().array() -= lambda;
  if (p > 0) M.bottomRows(p) = C.cast<cd>();
  Eigen::JacobiSVD<CMat> svd(M, Eigen::ComputeFullV);
  const Vec s = svd.singularValues();
  PbhTest t;
  t.lambda = lambda;
  t.tol = rank_tolerance(n + p, n, s.size() ? s(0) : 0.0, factor);
  t.sigma_min = s.size() ? s(s.size() - 1) : 0.0;
  Eigen::Index rank = 0;
  for (Eigen::Index j = 0; j < s.size(); ++j)
    if (s(j) > t.tol) ++rank;
  t.null = svd.matrixV().rightCols(n - rank);
  return t;
}

/// All unobservable modes of one rule: PBH at every computed eigenvalue (and at the mean of
/// each cluster of nearly equal eigenvalues, which is accurate to O(ε) even when the
/// individual eigenvalues of a defective cluster are not), then the rule's own unobservable
/// subspace as a cross-check for what PBH missed.
void rule_modes(int rule, const Mat& A, const Mat& C, const DetectabilitySettings& s,
                std::vector<UnobservableMode>& out, double& tol_used) {
  const int n = static_cast<int>(A.rows());
  if (n == 0) return;
  const double scale_a = sigma_max(A);
  // A defective pair splits into λ ± O(sqrt(ε‖A‖)): cluster at sqrt of the rank tolerance.
  const double cluster_tol = std::sqrt(n * kEps * s.tolerance_factor) * scale_a;
  const CVec ev = Eigen::EigenSolver<Mat>(A, false).eigenvalues();

  std::vector<UnobservableMode> found;
  std::vector<double> found_tol;
  auto add = [&](cd lambda, const CVec& v, double tol) {
    found_tol.push_back(tol);
    UnobservableMode m;
    m.rule = rule;
    m.eigenvalue = lambda;
    m.eigenvector = normalise_phase(v);
    // A mode on the boundary Re λ = −α (the FJRM's λ = 0 at α = 0) is computed as ±rounding:
    // count it as undetectable, since no gain moves it and decay α is not reached strictly.
    m.undetectable = lambda.real() >= -s.alpha - tol;
    found.push_back(std::move(m));
  };

  for (const auto& group : cluster(ev, cluster_tol)) {
    std::vector<cd> points;
    for (int j : group) points.push_back(ev(j));
    if (group.size() > 1) {
      cd mean = 0.0;
      for (int j : group) mean += ev(j);
      points.push_back(mean / static_cast<double>(group.size()));
    }
    PbhTest best;
    bool have = false;
    for (cd lambda : points) {
      PbhTest t = pbh_at(A, C, lambda, s.tolerance_factor);
      tol_used = std::max(tol_used, t.tol);
      if (!have || t.null.cols() > best.null.cols() ||
          (t.null.cols() == best.null.cols() && t.sigma_min < best.sigma_min)) {
        best = std::move(t);
        have = true;
      }
    }
    // The geometric multiplicity cannot exceed the cluster's algebraic multiplicity.
    const Eigen::Index nullity =
        std::min<Eigen::Index>(best.null.cols(), static_cast<Eigen::Index>(group.size()));
    for (Eigen::Index j = 0; j < nullity; ++j) add(best.lambda, best.null.col(j), best.tol);
  }

  // Cross-check: eigenvalues of A restricted to the rule's unobservable subspace N are exactly
  // its unobservable modes. Any PBH did not report is added (PBH at it, else from N).
  double tol_n = 0.0;
  const Mat N = largest_invariant_in_kernel({&A}, C, s.tolerance_factor, tol_n);
  tol_used = std::max(tol_used, tol_n);
  if (N.cols() > 0) {
    const Mat R = N.transpose() * A * N;
    Eigen::EigenSolver<Mat> es(R, true);
    const CVec mu = es.eigenvalues();
    const CMat W = es.eigenvectors();
    for (Eigen::Index j = 0; j < mu.size(); ++j) {
      const bool known = std::any_of(found.begin(), found.end(), [&](const UnobservableMode& m) {
        return std::abs(m.eigenvalue - mu(j)) <= cluster_tol + tol_n;
      });
      if (known) continue;
      PbhTest t = pbh_at(A, C, mu(j), s.tolerance_factor);
      tol_used = std::max(tol_used, t.tol);
      if (t.null.cols() > 0) {
        for (Eigen::Index c = 0; c < t.null.cols(); ++c) add(mu(j), t.null.col(c), t.tol);
      } else {
        add(mu(j), N.cast<cd>() * W.col(j), std::max(t.tol, tol_n));
      }
    }
  }

  // One geometric mode can be reported several times: a defective eigenvalue of order m comes
  // back from the eigensolver as m values λ + O(ε^(1/m)) (and again from the cross-check),
  // each with a numerically valid PBH null vector, all nearly parallel. Merge modes of this
  // rule whose eigenvectors agree to kSameDirection (then their eigenvalues agree to about
  // 2‖A‖·kSameDirection), keeping the mean eigenvalue: the sum over a perturbed defective
  // cluster is accurate to O(ε) where its members are not.
  constexpr double kSameDirection = 1e-4;  // sine of the angle between unit eigenvectors
  const std::size_t f = found.size();
  std::vector<int> parent(f);
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (std::size_t a = 0; a < f; ++a)
    for (std::size_t b = a + 1; b < f; ++b) {
      const double c = std::min(1.0, std::abs(found[a].eigenvector.dot(found[b].eigenvector)));
      const double sine = std::sqrt(std::max(0.0, 1.0 - c * c));
      const double close = 4.0 * kSameDirection * scale_a + found_tol[a] + found_tol[b];
      if (sine <= kSameDirection && std::abs(found[a].eigenvalue - found[b].eigenvalue) <= close)
        parent[root(static_cast<int>(a))] = root(static_cast<int>(b));
    }
  std::vector<UnobservableMode> merged;
  for (std::size_t a = 0; a < f; ++a) {
    if (root(static_cast<int>(a)) != static_cast<int>(a)) continue;
    cd sum = 0.0;
    double tol = 0.0;
    int count = 0;
    for (std::size_t b = 0; b < f; ++b)
      if (root(static_cast<int>(b)) == static_cast<int>(a)) {
        sum += found[b].eigenvalue;
        tol = std::max(tol, found_tol[b]);
        ++count;
      }
    UnobservableMode m = found[a];
    m.eigenvalue = sum / static_cast<double>(count);
    if (std::abs(m.eigenvalue.imag()) <= tol) m.eigenvalue.imag(0.0);
    m.undetectable = m.eigenvalue.real() >= -s.alpha - tol;
    merged.push_back(std::move(m));
  }
  found = std::move(merged);

  std::stable_sort(found.begin(), found.end(), [](const UnobservableMode& a, const UnobservableMode& b) {
    if (a.eigenvalue.real() != b.eigenvalue.real()) return a.eigenvalue.real() > b.eigenvalue.real();
    return a.eigenvalue.imag() > b.eigenvalue.imag();
  });
  for (auto& m : found) out.push_back(std::move(m));
}

// ---------------------------------------------------------------------------------------------
// Readable descriptions

/// Four significant digits, |·| <= zero shown as 0 (the descriptions' numbers).
std::string readable(double x, double zero) { return fmt_clean(x, 4, zero); }
std::string readable(cd z, double zero) { return fmt_complex(z, 4, zero); }

/// A basis of span(V) that reads well: reduced-row-echelon-like (pivot columns taken in state
/// order when their entry is at least half the largest remaining one, so multipliers stay
/// small), each vector rescaled so its largest-magnitude entry is +1, tiny entries zeroed.
/// Returns the vectors as columns.
Mat readable_basis(const Mat& V) {
  const Eigen::Index n = V.rows(), k = V.cols();
  Mat Bm = V.transpose();  // rows are basis vectors
  Eigen::Index row = 0;
  for (Eigen::Index col = 0; col < n && row < k; ++col) {
    const double rest = Bm.bottomRows(k - row).rightCols(n - col).cwiseAbs().maxCoeff();
    if (rest == 0.0) break;
    Eigen::Index r = 0;
    const double best = Bm.col(col).tail(k - row).cwiseAbs().maxCoeff(&r);
    if (best < 0.5 * rest) continue;
    Bm.row(row).swap(Bm.row(row + r));
    Bm.row(row) /= Bm(row, col);
    for (Eigen::Index o = 0; o < k; ++o)
      if (o != row) Bm.row(o) -= Bm(o, col) * Bm.row(row);
    ++row;
  }
  Mat out = Bm.transpose();
  for (Eigen::Index j = 0; j < k; ++j) {
    Eigen::Index imax = 0;
    out.col(j).cwiseAbs().maxCoeff(&imax);
    out.col(j) /= out(imax, j);
    for (Eigen::Index i = 0; i < n; ++i)
      if (std::abs(out(i, j)) < kDescriptionZero) out(i, j) = 0.0;
  }
  return out;
}

/// "x1 + x2 + x3", "x1 - 0.5*x2".
std::string combination(const Vec& c, const std::vector<std::string>& names) {
  std::string s;
  for (Eigen::Index i = 0; i < c.size(); ++i) {
    if (c(i) == 0.0) continue;
    const bool neg = c(i) < 0;
    const double mag = std::abs(c(i));
    if (s.empty()) s += neg ? "-" : "";
    else s += neg ? " - " : " + ";
    if (std::abs(mag - 1.0) > kDescriptionZero) s += readable(mag, 0.0) + "*";
    s += names[static_cast<std::size_t>(i)];
  }
  return s;
}

enum class Kind { CommonOffset, Single, General };

Kind kind_of(const Vec& c) {
  int nonzero = 0;
  bool ones = true;
  for (Eigen::Index i = 0; i < c.size(); ++i) {
    if (c(i) == 0.0) continue;
    ++nonzero;
    if (std::abs(c(i) - 1.0) > kDescriptionZero) ones = false;
  }
  if (nonzero == 1) return Kind::Single;
  return ones ? Kind::CommonOffset : Kind::General;
}

std::string qualified(const Vec& c, const std::vector<std::string>& names) {
  const std::string combo = combination(c, names);
  switch (kind_of(c)) {
    case Kind::CommonOffset: return combo + " move together (common offset)";
    case Kind::Single: return combo + " alone";
    case Kind::General: return combo + " move together in these proportions";
  }
  return combo;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string from_outputs(const std::vector<std::string>& outputs) {
  return outputs.empty() ? "unobservable (no outputs)" : "unobservable from " + join(outputs, ", ");
}

/// Two eigenvalue lists are the same multiset within tol (greedy nearest matching).
bool same_spectrum(const CVec& a, const CVec& b, double tol) {
  if (a.size() != b.size()) return false;
  std::vector<bool> used(static_cast<std::size_t>(b.size()), false);
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    Eigen::Index best = -1;
    double dist = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < b.size(); ++j)
      if (!used[static_cast<std::size_t>(j)] && std::abs(a(i) - b(j)) < dist) {
        dist = std::abs(a(i) - b(j));
        best = j;
      }
    if (best < 0 || dist > tol) return false;
    used[static_cast<std::size_t>(best)] = true;
  }
  return true;
}

std::string spectrum_text(const CVec& ev, double zero) {
  std::vector<std::string> parts;
  for (Eigen::Index i = 0; i < ev.size(); ++i) parts.push_back(readable(ev(i), zero));
  if (parts.size() == 1) return "eigenvalue " + parts[0];
  return "eigenvalues {" + join(parts, ", ") + "}";
}

CVec mean_restricted_eigenvalues(const std::vector<Mat>& A, const Mat& V) {
  Mat R = Mat::Zero(V.cols(), V.cols());
  for (const Mat& Ai : A) R += V.transpose() * Ai * V;
  R /= static_cast<double>(A.size());
  return Eigen::EigenSolver<Mat>(R, false).eigenvalues();
}

struct DescriptionData {
  const std::vector<std::string>& states;
  const std::vector<std::string>& outputs;
};

/// The line describing V (empty when V = {0}).
std::string subspace_line(const DetectabilityReport& rep, const DescriptionData& d, double alpha) {
  const Mat& V = rep.common_unobservable_basis;
  const Eigen::Index k = V.cols();
  if (k == 0) return "";
  const double scale = rep.data_scale;
  // Eigenvalues below the rank tolerance are zero at the precision of the data.
  const double zero = std::max(rep.tolerance, 1e-12 * scale);
  const double same_tol = zero + 1e-8 * scale;
  const Mat Bv = readable_basis(V);

  std::string s;
  if (k == 1) {
    s = combination(Bv.col(0), d.states) + ": ";
    const Kind kind = kind_of(Bv.col(0));
    if (kind == Kind::CommonOffset) s += "common offset, ";
    else if (kind == Kind::Single) s += "this state alone, ";
  } else {
    std::vector<std::string> combos;
    for (Eigen::Index j = 0; j < k; ++j) combos.push_back(combination(Bv.col(j), d.states));
    s = "span{" + join(combos, "; ") + "}: common unobservable subspace of dimension " +
        std::to_string(k) + ", ";
  }
  const auto& re = rep.restricted_eigenvalues;
  const std::size_t r = re.size();
  bool all_same = true;
  for (std::size_t i = 1; i < r; ++i) all_same = all_same && same_spectrum(re[0], re[i], same_tol);
  if (r == 1) {
    s += spectrum_text(re[0], zero) + " in rule 1";
  } else if (all_same) {
    s += spectrum_text(re[0], zero) + " in all " + std::to_string(r) + " rules";
  } else {
    double worst = -std::numeric_limits<double>::infinity();
    std::size_t at = 0;
    for (std::size_t i = 0; i < r; ++i)
      for (Eigen::Index j = 0; j < re[i].size(); ++j)
        if (re[i](j).real() > worst) {
          worst = re[i](j).real();
          at = i;
        }
    s += "eigenvalues differ by rule (largest real part " + readable(worst, zero) + " in rule " +
         std::to_string(at + 1) + ")";
  }
  if (k > 1) {
    // Equal or stable spectra per rule do not make the family stable: the average can fail.
    double rule_worst = -std::numeric_limits<double>::infinity();
    for (const CVec& ev : re)
      for (Eigen::Index j = 0; j < ev.size(); ++j) rule_worst = std::max(rule_worst, ev(j).real());
    const CVec& mu = rep.mean_restricted_eigenvalues;
    double worst = -std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < mu.size(); ++j) worst = std::max(worst, mu(j).real());
    const double limit = -alpha - rep.tolerance;
    if (worst >= limit && rule_worst < limit)
      s += ", but the average rule restricted to it has an eigenvalue with real part " +
           readable(worst, zero) + " (no common Lyapunov matrix on this subspace)";
    else if (!all_same)
      s += ", average rule: largest real part " + readable(worst, zero);
  }
  s += ", " + from_outputs(d.outputs);
  return s;
}

std::string describe(const DetectabilityReport& rep, const DescriptionData& d, double alpha) {
  std::vector<std::string> lines;
  const std::string sub = subspace_line(rep, d, alpha);
  if (!sub.empty()) lines.push_back(sub);
  const Mat& V = rep.common_unobservable_basis;
  const double zero = std::max(rep.tolerance, 1e-12 * rep.data_scale);
  std::size_t shown = 0, hidden = 0;
  for (const auto& m : rep.modes) {
    // Modes inside V are already described by the subspace line.
    if (V.cols() > 0) {
      const CVec v = m.eigenvector;
      const CVec off = v - V.cast<cd>() * (V.transpose().cast<cd>() * v);
      if (off.norm() <= kInSubspace) continue;
    }
    if (shown == kMaxModeLines) {
      ++hidden;
      continue;
    }
    std::string line = "rule " + std::to_string(m.rule + 1) + ": eigenvalue " +
                       readable(m.eigenvalue, zero) + " " + from_outputs(d.outputs);
    if (m.eigenvector.imag().norm() <= kDescriptionZero) {
      const Mat Bv = readable_basis(m.eigenvector.real().normalized());
      line += " (along " + combination(Bv.col(0), d.states) + ")";
    }
    line += m.undetectable ? ", undetectable (Re >= -alpha)" : ", stable (decays without help)";
    lines.push_back(line);
    ++shown;
  }
  if (hidden > 0) lines.push_back("... and " + std::to_string(hidden) + " more unobservable modes");
  if (lines.empty()) return "every mode of every rule is observable from " +
                            (d.outputs.empty() ? std::string("(no outputs)") : join(d.outputs, ", "));
  return join(lines, "\n");
}

// ---------------------------------------------------------------------------------------------
// Certificate

double min_eig_sym(const Mat& S) {
  if (S.size() == 0) return 0.0;
  Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (S + S.transpose()), Eigen::EigenvaluesOnly);
  return es.eigenvalues()(0);
}

/// Re-checks Z against the conditions of InfeasibilityCertificate with tolerances from the
/// rounding of the products (n·ε·‖A‖·‖Z‖, times the rank tolerance factor, plus the rank
/// tolerance itself, which bounds how exactly C V = 0 and A V = V R hold).
bool certificate_holds(const std::vector<Mat>& A, const Mat& C, const std::vector<Mat>& Z,
                       double alpha, double factor, double rank_tol) {
  const Eigen::Index n = C.cols();
  Mat sum = Mat::Zero(n, n);
  double trace = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < A.size(); ++i) {
    const double zn = sigma_max(Z[i]);
    const double tol_i = (n * kEps * factor * sigma_max(A[i]) + rank_tol) * zn;
    if (min_eig_sym(Z[i]) < -n * kEps * factor * zn) return false;
    if (C.rows() > 0 && sigma_max(C * Z[i]) > (n * kEps * factor * sigma_max(C) + rank_tol) * zn)
      return false;
    sum += A[i] * Z[i] + Z[i] * A[i].transpose() + 2.0 * alpha * Z[i];
    trace += Z[i].trace();
    scale += 2.0 * tol_i;
  }
  return trace > 0.0 && min_eig_sym(sum) >= -scale;
}

std::optional<InfeasibilityCertificate> build_certificate(const std::vector<Mat>& A, const Mat& C,
                                                          const DetectabilityReport& rep,
                                                          const DescriptionData& d,
                                                          const DetectabilitySettings& s,
                                                          std::string& note) {
  const Eigen::Index n = C.cols();
  const std::size_t r = A.size();
  const Mat& V = rep.common_unobservable_basis;
  const Eigen::Index k = V.cols();
  const double delta = rep.tolerance;

  auto finish = [&](std::vector<Mat> Z, std::string reason) -> std::optional<InfeasibilityCertificate> {
    double tr = 0.0;
    for (const Mat& Zi : Z) tr += Zi.trace();
    if (!(tr > 0.0)) return std::nullopt;
    for (Mat& Zi : Z) Zi /= tr;  // normalisation Σ tr Z_i = 1
    if (!certificate_holds(A, C, Z, s.alpha, s.tolerance_factor, delta)) return std::nullopt;
    InfeasibilityCertificate cert;
    cert.Z = std::move(Z);
    cert.alpha = s.alpha;
    cert.reason = std::move(reason);
    return cert;
  };

  // (b) Common Z_i = V S Vᵀ. Since A_i V = V R_i, Σ_i(A_i Z + Z A_iᵀ + 2αZ) = V·r(R̄S + SR̄ᵀ + 2αS)·Vᵀ
  // with R̄ the mean restricted matrix: S = Re(w wᴴ), R̄w = μw, gives r·2(Re μ + α)S ⪰ 0.
  // Candidates: eigenvectors of R̄ first, then of each R_i (used in every rule).
  if (k > 0) {
    std::vector<Mat> R(r);
    Mat Rbar = Mat::Zero(k, k);
    for (std::size_t i = 0; i < r; ++i) {
      R[i] = V.transpose() * A[i] * V;
      Rbar += R[i];
    }
    Rbar /= static_cast<double>(r);
    std::vector<const Mat*> sources = {&Rbar};
    // Each R_i as a candidate source costs one k × k eigenproblem; the final check is n × n.
    for (std::size_t i = 0; i < r && sources.size() <= 16; ++i) sources.push_back(&R[i]);
    const std::string line = subspace_line(rep, d, s.alpha);
    for (const Mat* src : sources) {
      Eigen::EigenSolver<Mat> es(*src, true);
      for (Eigen::Index j = 0; j < es.eigenvalues().size(); ++j) {
        if (es.eigenvalues()(j).real() < -s.alpha - delta) continue;
        const CVec w = es.eigenvectors().col(j);
        const Mat S = (w * w.adjoint()).real();
        // Screen in the k-dimensional space before the full check.
        const Mat sk = Rbar * S + S * Rbar.transpose() + 2.0 * s.alpha * S;
        if (min_eig_sym(sk) < -(k * kEps * s.tolerance_factor * sigma_max(Rbar) + delta) * sigma_max(S))
          continue;
        const Mat Zc = V * S * V.transpose();
        auto cert = finish(std::vector<Mat>(r, Zc),
                           line + "; Z_i = V S V^T in every rule (S from an eigenvector of " +
                               (src == &Rbar ? std::string("the average rule") : "one rule") +
                               " restricted to V, eigenvalue " +
                               readable(es.eigenvalues()(j), std::max(delta, 1e-300)) + ")");
        if (cert) return cert;
      }
    }
  }

  // (a) One rule's undetectable mode: A v = λv, Cv = 0, Re λ >= −α. Z_j = Re(v vᴴ) = aaᵀ + bbᵀ,
  // other Z_i = 0: A Z_j + Z_j Aᵀ + 2αZ_j = 2(Re λ + α)Z_j ⪰ 0. Most unstable first.
  std::vector<const UnobservableMode*> cand;
  for (const auto& m : rep.modes)
    if (m.undetectable) cand.push_back(&m);
  std::stable_sort(cand.begin(), cand.end(), [](const UnobservableMode* a, const UnobservableMode* b) {
    return a->eigenvalue.real() > b->eigenvalue.real();
  });
  const double zero = delta;
  for (std::size_t c = 0; c < cand.size() && c < 32; ++c) {
    const UnobservableMode& m = *cand[c];
    std::vector<Mat> Z(r, Mat::Zero(n, n));
    Z[static_cast<std::size_t>(m.rule)] = (m.eigenvector * m.eigenvector.adjoint()).real();
    auto cert = finish(std::move(Z), "rule " + std::to_string(m.rule + 1) + ": eigenvalue " +
                                         readable(m.eigenvalue, zero) + " " + from_outputs(d.outputs) +
                                         " with Re >= -alpha = " + readable(-s.alpha, 0.0) +
                                         "; Z = Re(v v^H) in that rule, 0 in the others");
    if (cert) return cert;
  }
  note = cand.empty() && k == 0
             ? "no certificate: no undetectable mode and no common unobservable subspace was found"
             : "no certificate: no candidate built from the unobservable modes or the common "
               "subspace passed the numerical re-check (Z_i >= 0, C Z_i = 0, sum >= 0)";
  return std::nullopt;
}

void check_inputs(const std::vector<Mat>& A, const Mat& C, const std::vector<std::string>& states,
                  const std::vector<std::string>& outputs) {
  const Eigen::Index n = static_cast<Eigen::Index>(states.size());
  if (A.empty()) throw std::invalid_argument("A: at least one rule (system matrix) is required");
  for (std::size_t i = 0; i < A.size(); ++i) {
    if (A[i].rows() != n || A[i].cols() != n)
      throw std::invalid_argument("A[" + std::to_string(i) + "] is " + std::to_string(A[i].rows()) +
                                  " x " + std::to_string(A[i].cols()) + ", expected " +
                                  std::to_string(n) + " x " + std::to_string(n) +
                                  " (one row and column per state name)");
    if (!A[i].allFinite())
      throw std::invalid_argument("A[" + std::to_string(i) + "] has a non-finite entry");
  }
  if (C.cols() != n)
    throw std::invalid_argument("C has " + std::to_string(C.cols()) + " columns, the model has " +
                                std::to_string(n) + " states");
  if (!C.allFinite()) throw std::invalid_argument("C has a non-finite entry");
  if (static_cast<Eigen::Index>(outputs.size()) != C.rows())
    throw std::invalid_argument("output_names has " + std::to_string(outputs.size()) +
                                " names, C has " + std::to_string(C.rows()) + " rows");
}

}  // namespace

void DetectabilitySettings::validate() const {
  if (!std::isfinite(alpha) || alpha < 0.0)
    throw std::invalid_argument("DetectabilitySettings::alpha must be finite and >= 0, got " +
                                std::to_string(alpha));
  if (!std::isfinite(tolerance_factor) || tolerance_factor <= 0.0)
    throw std::invalid_argument(
        "DetectabilitySettings::tolerance_factor must be finite and > 0, got " +
        std::to_string(tolerance_factor));
}

DetectabilityReport analyze_detectability(const std::vector<Mat>& A, const Mat& C,
                                          const std::vector<std::string>& state_names,
                                          const std::vector<std::string>& output_names,
                                          const DetectabilitySettings& settings) {
  settings.validate();
  check_inputs(A, C, state_names, output_names);
  const int n = static_cast<int>(state_names.size());
  const std::size_t r = A.size();

  DetectabilityReport rep;
  rep.alpha = settings.alpha;
  double tol = 0.0;

  // 1. PBH per rule.
  for (std::size_t i = 0; i < r; ++i)
    rule_modes(static_cast<int>(i), A[i], C, settings, rep.modes, tol);

  // 2. Common unobservable subspace V, presented in a readable orthonormal basis: Gram–Schmidt
  //    (in order) of the reduced-row-echelon-like basis, so that e.g. span{e1 + e2, e3} comes
  //    out as (1,1,0)/√2, (0,0,1) rather than as an arbitrary rotation of them.
  std::vector<const Mat*> Aptr;
  for (const Mat& Ai : A) Aptr.push_back(&Ai);
  Mat V = largest_invariant_in_kernel(Aptr, C, settings.tolerance_factor, tol);
  rep.tolerance = tol;
  const Eigen::Index k = V.cols();
  if (k > 0) {
    const Mat Bv = readable_basis(V);
    Eigen::HouseholderQR<Mat> qr(Bv);
    Mat Q = qr.householderQ() * Mat::Identity(n, k);
    const Mat Rq = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
    for (Eigen::Index j = 0; j < k; ++j)
      if (Rq(j, j) < 0) Q.col(j) = -Q.col(j);  // same orientation as the readable vectors
    V = Q.unaryExpr([](double x) { return x == 0.0 ? 0.0 : x; });  // no "-0" in printed bases
    for (Eigen::Index j = 0; j < k; ++j) rep.basis_descriptions.push_back(qualified(Bv.col(j), state_names));
  }
  rep.common_unobservable_basis = V;
  for (const Mat& Ai : A) {
    const Mat R = V.transpose() * Ai * V;
    rep.restricted_eigenvalues.push_back(k > 0 ? CVec(Eigen::EigenSolver<Mat>(R, false).eigenvalues())
                                               : CVec(0));
  }

  // 3. Quotient: rows of T are an orthonormal basis of V^⊥, so ker T = V and T⁺ = Tᵀ.
  const Mat Vperp = complement(V, n);
  rep.quotient_T = Vperp.transpose();
  rep.quotient_T_pinv = Vperp;

  // 4. "detectable" here means exactly: (i) every rule (A_i, C) passes PBH at every eigenvalue
  //    with Re λ >= −α (each rule is α-detectable: necessary for any design, since
  //    A_i − G_i C must have its spectrum left of −α), and (ii) on the common unobservable
  //    subspace V — where the error obeys e_V' = Σ h_i R_i e_V whatever the gains — neither any
  //    R_i = Vᵀ A_i V nor their average has an eigenvalue with Re >= −α (the average failing is
  //    a certificate that no common P exists, see build_certificate). It is a necessary-condition
  //    screen: "true" does not promise that the common-P LMI is feasible (the R_i may still lack
  //    a common Lyapunov matrix, and the coupling through the gains may fail); the LMI decides.
  //    Eigenvalues within the rank tolerance of −α count as failing.
  rep.data_scale = 0.0;
  for (const Mat& Ai : A) rep.data_scale = std::max(rep.data_scale, sigma_max(Ai));
  if (k > 0) rep.mean_restricted_eigenvalues = mean_restricted_eigenvalues(A, V);
  bool ok = std::none_of(rep.modes.begin(), rep.modes.end(),
                         [](const UnobservableMode& m) { return m.undetectable; });
  if (k > 0) {
    for (const CVec& ev : rep.restricted_eigenvalues)
      for (Eigen::Index j = 0; j < ev.size(); ++j)
        if (ev(j).real() >= -settings.alpha - tol) ok = false;
    const CVec& mu = rep.mean_restricted_eigenvalues;
    for (Eigen::Index j = 0; j < mu.size(); ++j)
      if (mu(j).real() >= -settings.alpha - tol) ok = false;
  }
  rep.detectable = ok;

  // 5. Certificate when no common-P design can exist.
  if (!ok) {
    const DescriptionData d{state_names, output_names};
    rep.certificate = build_certificate(A, C, rep, d, settings, rep.certificate_note);
  }
  return rep;
}

DetectabilityReport analyze_detectability(const TSModel& model, const DetectabilitySettings& settings) {
  return analyze_detectability(model.A, model.C, model.states, model.outputs, settings);
}

std::string describe_unobservable(const DetectabilityReport& report, const TSModel& model) {
  const Eigen::Index k = report.common_unobservable_basis.cols();
  if (k > 0 && report.common_unobservable_basis.rows() != model.n())
    throw std::invalid_argument("report: common_unobservable_basis has " +
                                std::to_string(report.common_unobservable_basis.rows()) +
                                " rows, the model has " + std::to_string(model.n()) + " states");
  for (const auto& m : report.modes)
    if (m.eigenvector.size() != model.n())
      throw std::invalid_argument("report: a mode's eigenvector has " +
                                  std::to_string(m.eigenvector.size()) + " entries, the model has " +
                                  std::to_string(model.n()) + " states");
  if (k > 0 && (report.restricted_eigenvalues.empty() ||
                report.mean_restricted_eigenvalues.size() != k))
    throw std::invalid_argument("report: restricted eigenvalues missing for the common subspace");
  const DescriptionData d{model.states, model.outputs};
  return describe(report, d, report.alpha);
}

TSModel quotient_model(const TSModel& model, const DetectabilityReport& report) {
  const Mat& T = report.quotient_T;
  const Mat& Tp = report.quotient_T_pinv;
  const Mat& V = report.common_unobservable_basis;
  const Eigen::Index n = model.n();
  if (T.cols() != n || Tp.rows() != n || Tp.cols() != T.rows())
    throw std::invalid_argument("report: quotient_T is " + std::to_string(T.rows()) + " x " +
                                std::to_string(T.cols()) + " (pinv " + std::to_string(Tp.rows()) +
                                " x " + std::to_string(Tp.cols()) + "), the model has " +
                                std::to_string(n) + " states");
  if (model.B.size() != model.A.size())
    throw std::invalid_argument("model: B has " + std::to_string(model.B.size()) +
                                " entries, A has " + std::to_string(model.A.size()));
  // Exactness needs A_i V ⊆ V: check the residual against the report's own rank tolerance
  // (a report of another model fails here).
  const double limit = 2.0 * report.tolerance * std::sqrt(static_cast<double>(std::max<Eigen::Index>(V.cols(), 1)));
  for (std::size_t i = 0; i < model.A.size(); ++i) {
    if (model.A[i].rows() != n || model.A[i].cols() != n)
      throw std::invalid_argument("model: A[" + std::to_string(i) + "] is not " + std::to_string(n) +
                                  " x " + std::to_string(n));
    if (V.cols() > 0) {
      const Mat X = model.A[i] * V;
      const double res = sigma_max(X - V * (V.transpose() * X));
      if (res > limit)
        throw std::invalid_argument("report: A[" + std::to_string(i) +
                                    "] does not leave the report's subspace V invariant (residual " +
                                    readable(res, 0.0) + " > " + readable(limit, 0.0) +
                                    "); was the report made for this model?");
    }
  }
  if (V.cols() > 0 && model.C.rows() > 0 && sigma_max(model.C * V) > limit)
    throw std::invalid_argument("report: C V is not zero; was the report made for this model?");

  TSModel q;
  q.name = model.name.empty() ? "observable quotient" : model.name + " (observable quotient)";
  for (Eigen::Index j = 0; j < T.rows(); ++j) q.states.push_back("q" + std::to_string(j + 1));
  q.inputs = model.inputs;
  q.outputs = model.outputs;
  for (std::size_t i = 0; i < model.A.size(); ++i) {
    q.A.push_back(T * model.A[i] * Tp);
    q.B.push_back(T * model.B[i]);
  }
  q.C = model.C * Tp;
  q.input_range = model.input_range;  // the input is unchanged by the change of state
  return q;
}

}  // namespace tsobs
