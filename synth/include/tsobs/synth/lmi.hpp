#pragma once
// The LMI layer (docs/design.md §4): scalar decision variables, symmetric blocks that are affine in
// them (plus bilinear terms x_a·x_b, used only for the α·P of max-alpha), a linear objective.
//
//   minimise  cᵀx
//   subject to  M_k(x) = F_k0 + Σ_j x_j F_kj + Σ x_a x_b F_kab  ⪯  −ε I   for every block k
//               lower_j <= x_j <= upper_j
//
// Blocks store only lower-triangle entries (row >= col). Never a strict inequality: ε > 0 is
// the explicit margin, and a "maximise the margin" problem carries t as a variable (−t I term).

#include "tsobs/model/eigen_abi.hpp"

#include <Eigen/Dense>

#include <limits>
#include <string>
#include <vector>

namespace tsobs::synth {

using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// One coefficient of a block: (row, col) of F_var (var = -1: the constant F_0). row >= col.
struct Coef {
  int var;
  int row;
  int col;
  double value;
};
/// One bilinear coefficient: x_a·x_b·value at (row, col), row >= col.
struct BilinearCoef {
  int var_a;
  int var_b;
  int row;
  int col;
  double value;
};

struct Block {
  std::string name;   ///< e.g. "rule 3", "P >= I", "||W_2|| <= kW"
  int size = 0;
  std::vector<Coef> coefs;
  std::vector<BilinearCoef> bilinear;
  /// Dense M_k(x) (symmetric).
  Mat evaluate(const Vec& x) const;
  /// ∂M_k/∂x_j as dense matrices is never formed by backends; this is for tests.
  Mat derivative(const Vec& x, int var) const;
};

struct Variable {
  std::string name;
  double lower = -kInf;
  double upper = kInf;
};

struct Problem {
  std::vector<Variable> vars;
  std::vector<Block> blocks;
  Vec c;                 ///< objective: minimise cᵀx
  double epsilon = 0.0;  ///< blocks ⪯ −ε I
  int num_vars() const { return static_cast<int>(vars.size()); }
  bool has_bilinear() const;
  /// Adds a variable and returns its index.
  int add_var(std::string name, double lower = -kInf, double upper = kInf);
  /// Throws std::invalid_argument naming the block / coefficient when indices are out of range,
  /// row < col, a value is not finite, or c has the wrong size.
  void validate() const;
  /// max_k λ_max(M_k(x)) + ε: <= 0 means x satisfies every block (dense, for checks).
  double worst_violation(const Vec& x) const;
};

}  // namespace tsobs::synth
