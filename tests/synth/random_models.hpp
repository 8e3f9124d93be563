#pragma once
// Seeded random T-S models shared by the synth tests (test_barrier_backend, test_reduced,
// test_design_reduced): n = 6, p = 2, r rules A_i = R_i − (λ_max(He R_i)/2 + 1.1) I, so
// He(A_i) ⪯ −2.2 I and P = I, W = 0 is strictly feasible for lipschitz at γ > 1/1.2 and for
// nominal at t > −2.2 (a feasible problem, and P ⪰ I keeps γ* > 0: a bounded optimum). Rules are
// drawn in order from one stream, so the first r rules of a larger family are the smaller family.

#include "tsobs/model/ts_model.hpp"

#include <Eigen/Eigenvalues>

#include <random>
#include <string>

namespace tsobs::test {

/// C = [e1ᵀ; e4ᵀ + c25·e5ᵀ] (c25 couples the second output to x5).
inline TSModel random_ts_model(int rules, unsigned seed, double c25 = 0.5) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  TSModel m;
  m.name = "random";
  const int n = 6;
  for (int i = 0; i < n; ++i) m.states.push_back("x" + std::to_string(i + 1));
  m.inputs = {"u"};
  m.outputs = {"y1", "y2"};
  m.C = Mat::Zero(2, n);
  m.C(0, 0) = 1.0;
  m.C(1, 3) = 1.0;
  m.C(1, 4) = c25;
  for (int i = 0; i < rules; ++i) {
    Mat R(n, n);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) R(a, b) = g(rng);
    Eigen::SelfAdjointEigenSolver<Mat> es(R + R.transpose(), Eigen::EigenvaluesOnly);
    m.A.push_back(R - (es.eigenvalues().maxCoeff() / 2.0 + 1.1) * Mat::Identity(n, n));
    Mat B = Mat::Zero(n, 1);
    B(3, 0) = 1.0;
    m.B.push_back(B);
  }
  return m;
}

/// random_ts_model plus a fixed structured mismatch channel H = −e4 + 0.5e5, E = e1ᵀ − e2ᵀ.
inline TSModel random_ts_model_with_mismatch(int rules, unsigned seed) {
  const int n = 6;
  TSModel m = random_ts_model(rules, seed);
  Mismatch mm;
  mm.H = Mat::Zero(n, 1);
  mm.H(3, 0) = -1.0;
  mm.H(4, 0) = 0.5;
  mm.E = Mat::Zero(1, n);
  mm.E(0, 0) = 1.0;
  mm.E(0, 1) = -1.0;
  m.mismatch = mm;
  return m;
}

}  // namespace tsobs::test
