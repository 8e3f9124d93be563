// The LMI layer (lmi.hpp, docs/design.md §4): dense evaluation of the blocks, for checks and tests.
// Backends read the sparse coefficients directly and never call these in their inner loops.

#include "tsobs/synth/lmi.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace tsobs::synth {

namespace {

// Copies the stored lower triangle to the upper one (coefficients are lower-triangle only).
void symmetrise_from_lower(Mat& M) {
  for (int c = 0; c < M.cols(); ++c)
    for (int r = c + 1; r < M.rows(); ++r) M(c, r) = M(r, c);
}

double lambda_max(const Mat& M) {
  if (M.rows() == 0) return -kInf;
  Eigen::SelfAdjointEigenSolver<Mat> es(M, Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) return kInf;  // treated as violated, never as satisfied
  return es.eigenvalues().maxCoeff();
}

}  // namespace

Mat Block::evaluate(const Vec& x) const {
  Mat M = Mat::Zero(size, size);
  for (const Coef& c : coefs) M(c.row, c.col) += (c.var < 0 ? 1.0 : x(c.var)) * c.value;
  for (const BilinearCoef& b : bilinear) M(b.row, b.col) += x(b.var_a) * x(b.var_b) * b.value;
  symmetrise_from_lower(M);
  return M;
}

Mat Block::derivative(const Vec& x, int var) const {
  Mat D = Mat::Zero(size, size);
  for (const Coef& c : coefs)
    if (c.var == var && var >= 0) D(c.row, c.col) += c.value;
  // d(x_a x_b)/dx_var: x_b if var == a, plus x_a if var == b (2 x_a when a == b).
  for (const BilinearCoef& b : bilinear) {
    if (b.var_a == var) D(b.row, b.col) += x(b.var_b) * b.value;
    if (b.var_b == var) D(b.row, b.col) += x(b.var_a) * b.value;
  }
  symmetrise_from_lower(D);
  return D;
}

bool Problem::has_bilinear() const {
  return std::any_of(blocks.begin(), blocks.end(), [](const Block& b) { return !b.bilinear.empty(); });
}

int Problem::add_var(std::string name, double lower, double upper) {
  vars.push_back(Variable{std::move(name), lower, upper});
  return num_vars() - 1;
}

void Problem::validate() const {
  const int nv = num_vars();
  auto fail = [](const std::string& what) { throw std::invalid_argument(what); };
  for (int j = 0; j < nv; ++j) {
    const Variable& v = vars[j];
    const std::string who = "variable " + std::to_string(j) + " '" + v.name + "'";
    if (std::isnan(v.lower) || std::isnan(v.upper)) fail(who + ": bound is NaN");
    if (v.lower == kInf || v.upper == -kInf) fail(who + ": lower bound +inf or upper bound -inf");
    if (v.lower > v.upper) {
      std::ostringstream os;
      os << who << ": lower bound " << v.lower << " > upper bound " << v.upper;
      fail(os.str());
    }
  }
  if (c.size() != nv)
    fail("objective c has " + std::to_string(c.size()) + " entries, the problem has " +
         std::to_string(nv) + " variables");
  if (!c.allFinite()) fail("objective c has non-finite entries");
  if (!std::isfinite(epsilon) || epsilon < 0.0) fail("epsilon must be finite and >= 0");
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    const Block& b = blocks[k];
    const std::string who = "block " + std::to_string(k) + " '" + b.name + "'";
    if (b.size <= 0) fail(who + ": size " + std::to_string(b.size) + " (expected >= 1)");
    auto check_entry = [&](const std::string& coef, int row, int col, double value) {
      if (row < 0 || row >= b.size || col < 0 || col >= b.size)
        fail(who + ", " + coef + ": entry (" + std::to_string(row) + ", " + std::to_string(col) +
             ") outside a block of size " + std::to_string(b.size));
      if (row < col)
        fail(who + ", " + coef + ": entry (" + std::to_string(row) + ", " + std::to_string(col) +
             ") is above the diagonal (blocks store row >= col)");
      if (!std::isfinite(value)) fail(who + ", " + coef + ": value is not finite");
    };
    for (std::size_t i = 0; i < b.coefs.size(); ++i) {
      const Coef& cf = b.coefs[i];
      const std::string coef = "coefficient " + std::to_string(i);
      if (cf.var < -1 || cf.var >= nv)
        fail(who + ", " + coef + ": variable index " + std::to_string(cf.var) + " outside [-1, " +
             std::to_string(nv) + ")");
      check_entry(coef, cf.row, cf.col, cf.value);
    }
    for (std::size_t i = 0; i < b.bilinear.size(); ++i) {
      const BilinearCoef& bc = b.bilinear[i];
      const std::string coef = "bilinear coefficient " + std::to_string(i);
      if (bc.var_a < 0 || bc.var_a >= nv || bc.var_b < 0 || bc.var_b >= nv)
        fail(who + ", " + coef + ": variable indices (" + std::to_string(bc.var_a) + ", " +
             std::to_string(bc.var_b) + ") outside [0, " + std::to_string(nv) + ")");
      check_entry(coef, bc.row, bc.col, bc.value);
    }
  }
}

double Problem::worst_violation(const Vec& x) const {
  if (x.size() != num_vars())
    throw std::invalid_argument("worst_violation: x has " + std::to_string(x.size()) +
                                " entries, the problem has " + std::to_string(num_vars()) + " variables");
  double worst = -kInf;
  for (const Block& b : blocks) worst = std::max(worst, lambda_max(b.evaluate(x)));
  if (!x.allFinite()) return kInf;
  return worst + epsilon;
}

}  // namespace tsobs::synth
