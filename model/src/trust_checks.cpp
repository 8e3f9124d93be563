// Witness checks of the numbers a model file gives (trust_checks.hpp, docs/design.md §11).
#include "tsobs/model/trust_checks.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/model/model_file.hpp"

#include <cmath>
#include <limits>
#include <random>

namespace tsobs {

namespace {

std::string point(const std::vector<std::string>& names, const Vec& x) {
  std::string s = "(";
  for (Eigen::Index i = 0; i < x.size(); ++i)
    s += (i ? ", " : "") + names[static_cast<std::size_t>(i)] + " = " + fmt(x(i), 8);
  return s + ")";
}

void check_premise_ranges(const TSModel& m) {
  if (!m.domain) return;
  const Box& d = *m.domain;
  for (std::size_t j = 0; j < m.premises.size(); ++j) {
    const Premise& pr = m.premises[j];
    if (pr.coeffs.size() != m.n()) continue;
    // c·x is extreme at the corner that takes each coordinate's end by the sign of c.
    Vec lo_x(m.n()), hi_x(m.n());
    for (int k = 0; k < m.n(); ++k) {
      lo_x(k) = pr.coeffs(k) >= 0.0 ? d.lo(k) : d.hi(k);
      hi_x(k) = pr.coeffs(k) >= 0.0 ? d.hi(k) : d.lo(k);
    }
    // Rounding of the dot product: n·u·Σ|c_k x_k| (Higham 2002 §3.1), doubled.
    auto slack = [&](const Vec& x) {
      return 2.0 * m.n() * std::numeric_limits<double>::epsilon() * pr.coeffs.cwiseAbs().dot(x.cwiseAbs());
    };
    const double qlo = pr.coeffs.dot(lo_x), qhi = pr.coeffs.dot(hi_x);
    const std::string f = "premises[" + std::to_string(j) + "]";
    if (qhi > pr.max + slack(hi_x) || qlo < pr.min - slack(lo_x)) {
      const bool high = qhi > pr.max + slack(hi_x);
      throw ModelFileError(f + ": '" + pr.name + "' reaches " + fmt(high ? qhi : qlo, 8) + " at the domain corner " +
                           point(m.states, high ? hi_x : lo_x) + ", outside the given [" + fmt(pr.min, 8) + ", " +
                           fmt(pr.max, 8) + "]: the memberships would be clipped inside the domain, where the T-S model "
                           "would not be the plant. Give at least [" + fmt(qlo, 8) + ", " + fmt(qhi, 8) + "]");
    }
  }
}

void check_jacobian_vertices(const TSModel& m) {
  if (!m.domain || !m.plant || m.jacobian_vertices.empty() || m.jacobian_vertices_from != Provenance::Given) return;
  Mat lo = m.jacobian_vertices[0], hi = m.jacobian_vertices[0];
  for (const Mat& J : m.jacobian_vertices) {
    lo = lo.cwiseMin(J);
    hi = hi.cwiseMax(J);
  }
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const Vec& x : domain_samples(*m.domain, 2000)) {
    Vec u = Vec::Zero(m.m());
    if (m.input_range)
      for (int k = 0; k < m.m(); ++k) u(k) = m.input_range->lo(k) + unit(rng) * (m.input_range->hi(k) - m.input_range->lo(k));
    const Mat J = m.plant->jacobian(x, u);
    for (int r = 0; r < m.n(); ++r)
      for (int c = 0; c < m.n(); ++c) {
        // The plant's Jacobian is computed in floating point: 1e-9 relative to the entry's scale
        // is far above its rounding and far below a wrong vertex set.
        const double tol = 1e-9 * (1.0 + std::max(std::abs(lo(r, c)), std::abs(hi(r, c))));
        if (J(r, c) < lo(r, c) - tol || J(r, c) > hi(r, c) + tol)
          throw ModelFileError("jacobian_vertices: the plant's Jacobian entry (" + std::to_string(r + 1) + "," +
                               std::to_string(c + 1) + ") is " + fmt(J(r, c), 8) + " at x = " + point(m.states, x) +
                               ", outside the range [" + fmt(lo(r, c), 8) + ", " + fmt(hi(r, c), 8) +
                               "] of the given vertices: their convex hull does not contain the Jacobian on the domain, "
                               "so dmvt would prove nothing");
      }
  }
}

}  // namespace

std::vector<Vec> domain_samples(const Box& d, int random, unsigned long long seed) {
  std::vector<Vec> pts;
  const auto n = d.lo.size();
  pts.push_back(0.5 * d.lo + 0.5 * d.hi);
  if (n <= 10)
    for (unsigned mask = 0; mask < (1u << n); ++mask) {
      Vec x(n);
      for (Eigen::Index k = 0; k < n; ++k) x(k) = (mask >> k) & 1u ? d.hi(k) : d.lo(k);
      pts.push_back(x);
    }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < random; ++i) {
    Vec x(n);
    for (Eigen::Index k = 0; k < n; ++k) x(k) = std::min(d.hi(k), d.lo(k) + unit(rng) * (d.hi(k) - d.lo(k)));
    pts.push_back(x);
  }
  return pts;
}

void check_given_numbers(const TSModel& model) {
  check_premise_ranges(model);
  check_jacobian_vertices(model);
}

}  // namespace tsobs
