// The observer's right-hand side (docs/design.md §2); see observer.hpp. The loops here are the
// reference the C generator (codegen/) writes out: change one, change the other.
#include "tsobs/verify/observer.hpp"

#include <Eigen/QR>

#include <stdexcept>
#include <string>

namespace tsobs::verify {

namespace {

bool premises_computable(const TSModel& m) {
  if (m.rules() <= 1) return true;
  if (m.premises.empty()) return false;
  if (m.plant) return true;
  for (const Premise& p : m.premises)
    if (p.coeffs.size() != m.n()) return false;
  return true;
}

/// s + Σ_l M(a, l) v(l), summed from l = 0 upwards (the order the generated C code repeats).
double row_dot(const Mat& M, Eigen::Index a, const Vec& v, double s = 0.0) {
  for (Eigen::Index l = 0; l < v.size(); ++l) s += M(a, l) * v(l);
  return s;
}

}  // namespace

Observer::Observer(TSModel model, GainsFile gains) : model_(std::move(model)), gains_(std::move(gains)) {
  model_.validate();
  const int n = model_.n();
  gains_.validate(n, model_.p(), model_.rules());
  for (std::size_t i = 0; i < gains_.G.size(); ++i)
    if (gains_.G[i].rows() != n || gains_.G[i].cols() != model_.p())
      throw std::invalid_argument("gains.G[" + std::to_string(i) + "]: is " + std::to_string(gains_.G[i].rows()) + "x" +
                                  std::to_string(gains_.G[i].cols()) + ", expected " + std::to_string(n) + "x" +
                                  std::to_string(model_.p()));
  if (!gains_.common_gain && static_cast<int>(gains_.G.size()) != model_.rules())
    throw std::invalid_argument("gains.G: " + std::to_string(gains_.G.size()) + " gains for " +
                                std::to_string(model_.rules()) + " rules");
  if (gains_.condition == "dmvt") {
    // The dmvt observer copies the nonlinear plant: x̂' = f(x̂, u) + G(y − ŷ).
    if (!gains_.common_gain || gains_.G.size() != 1)
      throw std::invalid_argument("gains: dmvt needs one common gain, got " + std::to_string(gains_.G.size()));
    if (!model_.plant && !(model_.rules() == 1 || premises_computable(model_)))
      throw std::invalid_argument("model: '" + model_.name +
                                  "' has no plant f(x, u), which the dmvt observer x^' = f(x^, u) + G(y - C x^) runs");
    form_ = ObserverForm::CommonGainNonlinear;
    return;
  }
  if (!premises_computable(model_))
    throw std::invalid_argument("model: '" + model_.name + "' has " + std::to_string(model_.rules()) +
                                " rules but no way to compute its premises (no plant, premises not linear in the "
                                "state): the observer's memberships cannot be evaluated");
  if (model_.rules() > 1 && model_.premises_measured())
    C_pinv_ = Eigen::CompleteOrthogonalDecomposition<Mat>(model_.C).pseudoInverse();
}

const Mat& Observer::gain(int i) const {
  return gains_.common_gain ? gains_.G[0] : gains_.G[static_cast<std::size_t>(i)];
}

Vec Observer::rhs(const Vec& xhat, const Vec& u, const Vec& y) const {
  const Eigen::Index n = model_.n(), p = model_.p();
  if (xhat.size() != n || u.size() != model_.m() || y.size() != p)
    throw std::invalid_argument("Observer::rhs: x^, u, y have " + std::to_string(xhat.size()) + ", " +
                                std::to_string(u.size()) + ", " + std::to_string(y.size()) + " entries, expected " +
                                std::to_string(n) + ", " + std::to_string(model_.m()) + ", " + std::to_string(p));
  Vec innovation(p);
  for (Eigen::Index j = 0; j < p; ++j) innovation(j) = y(j) - row_dot(model_.C, j, xhat);

  Vec d = Vec::Zero(n);
  if (form_ == ObserverForm::CommonGainNonlinear) {
    Vec f(n);
    if (model_.plant) {
      f = model_.plant->f(xhat, u);
    } else if (model_.rules() == 1) {
      for (Eigen::Index a = 0; a < n; ++a) f(a) = row_dot(model_.B[0], a, u, row_dot(model_.A[0], a, xhat));
    } else {
      f = model_.ts_rhs(xhat, u);
    }
    for (Eigen::Index a = 0; a < n; ++a) d(a) = f(a) + row_dot(gains_.G[0], a, innovation);
    return d;
  }

  Vec h;
  if (model_.rules() == 1) {
    h = Vec::Ones(1);
  } else if (premises_from_output()) {
    Vec point(n);
    for (Eigen::Index a = 0; a < n; ++a) point(a) = xhat(a) + row_dot(C_pinv_, a, innovation);
    h = model_.memberships(model_.premise_values(point));  // clipped to the premise bounds
  } else {
    h = model_.memberships(model_.premise_values(xhat));
  }
  for (int i = 0; i < model_.rules(); ++i) {
    if (h(i) == 0.0) continue;
    const std::size_t k = static_cast<std::size_t>(i);
    for (Eigen::Index a = 0; a < n; ++a) {
      double v = row_dot(model_.A[k], a, xhat);
      v = row_dot(model_.B[k], a, u, v);
      v = row_dot(gain(i), a, innovation, v);
      d(a) += h(i) * v;
    }
  }
  return d;
}

}  // namespace tsobs::verify
