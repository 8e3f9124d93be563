#pragma once
// One-rule (linear) models and their nominal gains files, shared by the verify tests
// (test_simulate, test_input_signal): x' = A x + B u, y = C x, where closed-form solutions and the
// matrix exponential give the independent answers.

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/model/ts_model.hpp"

#include <initializer_list>
#include <string>
#include <vector>

namespace tsobs::test {

/// An r × c matrix from its entries row by row.
inline Mat M(int r, int c, std::initializer_list<double> v) {
  Mat out(r, c);
  auto it = v.begin();
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) out(i, j) = *it++;
  return out;
}

/// x' = A x + B u, y = C x, one rule; states x1…, outputs y1…, inputs named as given (u1… when
/// none are).
inline TSModel linear_model(const Mat& A, const Mat& B, const Mat& C, std::vector<std::string> inputs = {}) {
  TSModel m;
  m.name = "linear";
  for (int i = 0; i < A.rows(); ++i) m.states.push_back("x" + std::to_string(i + 1));
  if (inputs.empty())
    for (int i = 0; i < B.cols(); ++i) inputs.push_back("u" + std::to_string(i + 1));
  m.inputs = inputs;
  for (int i = 0; i < C.rows(); ++i) m.outputs.push_back("y" + std::to_string(i + 1));
  m.A = {A};
  m.B = {B};
  m.C = C;
  m.validate();
  return m;
}

/// The reference plant of the simulation tests: A = [0 1; −2 −3], B = (0, 1), C = [1 0], and the
/// gain G = (3, −6), with which A − GC has the characteristic polynomial
/// s² + (3 + g1)s + (3 g1 + 2 + g2) = (s + 1)(s + 5): eigenvalues −1 and −5.
inline const Mat kA = M(2, 2, {0, 1, -2, -3});
inline const Mat kB = M(2, 1, {0, 1});
inline const Mat kC = M(1, 2, {1, 0});
inline const Mat kG = M(2, 1, {3, -6});

/// A nominal gains file for m with gains G (one per rule), P (identity when empty) and α.
inline GainsFile nominal_gains(const TSModel& m, std::vector<Mat> G, Mat P = Mat(), double alpha = 0.0) {
  GainsFile g;
  g.model_name = m.name;
  g.model_fingerprint = model_fingerprint(m);
  g.condition = "nominal";
  g.objective = "feasible";
  g.P = P.size() == 0 ? Mat::Identity(m.n(), m.n()) : P;
  g.G = std::move(G);
  g.alpha = alpha;
  return g;
}

}  // namespace tsobs::test
