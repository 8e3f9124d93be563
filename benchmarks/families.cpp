// Problem families of the benchmark (families.hpp).

#include "families.hpp"

#include "tsobs/model/model_file.hpp"
#include "tsobs/model/ts_model.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace tsobs::bench {

namespace {

constexpr int kStates = 6;
constexpr int kOutputs = 2;
/// Spread of the vertices around A0 (‖A_i − A0‖₂ <= kDelta): large enough that the rules differ
/// (the LMI is not one block repeated), small enough that every vertex stays well damped.
constexpr double kDelta = 0.5;

/// Standard normal numbers from mt19937_64 by Box–Muller: reproducible across standard libraries.
class Gaussian {
 public:
  explicit Gaussian(std::uint64_t seed) : rng_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    // (rng >> 11)·2⁻⁵³ is uniform on [0, 1); 1 − u is in (0, 1], so the log is finite.
    const double u1 = 1.0 - static_cast<double>(rng_() >> 11) * 0x1.0p-53;
    const double u2 = static_cast<double>(rng_() >> 11) * 0x1.0p-53;
    const double rad = std::sqrt(-2.0 * std::log(u1));
    spare_ = rad * std::sin(2.0 * std::numbers::pi * u2);
    has_spare_ = true;
    return rad * std::cos(2.0 * std::numbers::pi * u2);
  }
  Mat matrix(int rows, int cols) {
    Mat M(rows, cols);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) M(i, j) = (*this)();
    return M;
  }

 private:
  std::mt19937_64 rng_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

/// Independent stream per purpose: splitmix-style offsets of the seed.
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream) { return seed + 0x9E3779B97F4A7C15ULL * (stream + 1); }

nlohmann::json state_map(const Vec& v) {
  nlohmann::json j = nlohmann::json::object();
  for (int i = 0; i < v.size(); ++i) j["x" + std::to_string(i + 1)] = v(i);
  return j;
}

}  // namespace

nlohmann::json fjrm_model_json(const std::string& premise_set) {
  if (premise_set != "z2" && premise_set != "paper16")
    throw std::invalid_argument("premise_set: expected z2 or paper16, got '" + premise_set + "'");
  // Table 3 parameters and Table 4 domain are the plant's defaults (fjrm.hpp); only the sensor
  // set differs from the paper: the encoder x1 makes the common angle offset observable
  // (docs/design.md §2), so a common-P design exists.
  return {{"plant", "fjrm"},
          {"name", "fjrm-" + premise_set + "-encoder"},
          {"coordinates", "full"},
          {"premise_set", premise_set},
          {"measured", {"x1", "x4"}},
          {"input_range", {-1.0, 1.0}}};
}

nlohmann::json fjrm_twist_model_json(const std::string& premise_set) {
  if (premise_set != "z2" && premise_set != "paper16")
    throw std::invalid_argument("premise_set: expected z2 or paper16, got '" + premise_set + "'");
  return {{"plant", "fjrm"},
          {"name", "fjrm-" + premise_set + "-twist"},
          {"coordinates", "twist"},
          {"premise_set", premise_set},
          {"measured", {"x4"}},
          {"input_range", {-1.0, 1.0}}};
}

nlohmann::json synthetic_model_json(int premises, std::uint64_t seed) {
  if (premises < 1 || premises > 20)
    throw std::invalid_argument("premises: expected 1..20, got " + std::to_string(premises));
  const int n = kStates;

  // A0 = −I + S + N: S skew (imaginary eigenvalues, so the modes oscillate), N strictly lower
  // triangular and small (non-normal coupling). Hurwitz by construction up to N; checked.
  Gaussian g0(stream_seed(seed, 0));
  const Mat G = g0.matrix(n, n);
  Mat N = 0.2 * g0.matrix(n, n);
  N = N.triangularView<Eigen::StrictlyLower>().toDenseMatrix();
  const Mat A0 = -Mat::Identity(n, n) + 0.5 * (G - G.transpose()) + N;
  const double re_max = A0.eigenvalues().real().maxCoeff();
  if (!(re_max < -0.5))
    throw std::logic_error("synthetic family: A0 is not Hurwitz enough for seed " + std::to_string(seed) +
                           " (max Re eig " + std::to_string(re_max) + "); choose another seed");
  const Mat B = g0.matrix(n, 1);
  Mat C = g0.matrix(kOutputs, n);
  for (int k = 0; k < kOutputs; ++k) C.row(k).normalize();

  // ΔA_j and the premise coefficients from a stream per premise: the same for every row.
  std::vector<Mat> dA;
  nlohmann::json prem = nlohmann::json::array();
  for (int j = 0; j < premises; ++j) {
    Gaussian gj(stream_seed(seed, 1000 + static_cast<std::uint64_t>(j)));
    Mat D = gj.matrix(n, n);
    D /= Eigen::JacobiSVD<Mat>(D).singularValues()(0);
    dA.push_back(D);
    Vec coeffs = gj.matrix(n, 1).col(0);
    coeffs.normalize();
    prem.push_back({{"name", "z" + std::to_string(j + 1)}, {"min", -1.0}, {"max", 1.0}, {"coeffs", state_map(coeffs)}});
  }

  const int rules = 1 << premises;
  nlohmann::json rj = nlohmann::json::array();
  for (int i = 0; i < rules; ++i) {
    Mat A = A0;
    for (int j = 0; j < premises; ++j) A += (rule_bit(i, j, premises) ? 1.0 : -1.0) * (kDelta / premises) * dA[j];
    rj.push_back({{"A", matrix_to_json(A)}, {"B", matrix_to_json(B)}});
  }
  nlohmann::json states = nlohmann::json::array();
  for (int i = 0; i < n; ++i) states.push_back("x" + std::to_string(i + 1));
  return {{"name", "synthetic-p" + std::to_string(premises) + "-seed" + std::to_string(seed)},
          {"description", "tsobs_bench synthetic family (benchmarks/families.hpp)"},
          {"states", states},
          {"inputs", {"u"}},
          {"outputs", {"y1", "y2"}},
          {"rules", rj},
          {"C", matrix_to_json(C)},
          {"premises", prem}};
}

std::string family_description() {
  return "FJRM rows: the exact T-S model of the flexible-joint robot (Table 3 parameters, Table 4 domain) "
         "with the encoder and velocity sensors y = (x1, x4), premise set z2 (2 rules) or paper16 (16 rules, "
         "Table 2). Synthetic rows: n = 6 states, 1 input, p_out = 2 outputs (random unit-norm rows of C), "
         "P independent premises z_j in [-1, 1] and r = 2^P rules A_i = A0 + (0.5/P) sum_j (+-1) dA_j "
         "(+1 for Big, Table 2 bit order), with ||dA_j||_2 = 1 and A0 = -I + skew + small strictly lower "
         "part (Hurwitz, max Re eig < -0.5). The 1/P scaling keeps every vertex within 0.5 of A0 in "
         "spectral norm for every r, so the optimum is bounded and of the same order across rows; dA_j come "
         "from one mt19937_64 stream per premise, so the rows are nested.";
}

}  // namespace tsobs::bench
