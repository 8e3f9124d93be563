#pragma once
// Simulation of the nonlinear plant with the fuzzy observer (docs/design.md §2, §6.4–5).

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/verify/discrete_observer.hpp"
#include "tsobs/verify/input_signal.hpp"

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace tsobs::verify {

struct SimulationSettings {
  double t_end = 20.0;         ///< horizon [s]
  double rel_tol = 1e-8;       ///< Dormand–Prince relative error tolerance
  double abs_tol = 1e-10;      ///< absolute error tolerance
  double output_dt = 0.01;     ///< sampling of the stored trajectory [s]
  double max_step = 0.01;      ///< largest integration step [s] (resolves u = sin πt)
  Vec x0;                      ///< plant initial state (empty: zeros, "from rest")
  /// Initial estimation error e(0) = x(0) − x̂(0), so x̂(0) = x(0) − e(0). Empty: 0.1 on every
  /// state (0.1 rad / 0.1 rad/s for the FJRM: small against the domain, large against the
  /// integration tolerances).
  Vec error0;
  /// Input u(t) (input_signal.hpp); input.u empty: sin(πt) on every input (the paper's test
  /// input). It must be finite at every sample time (checked before the run).
  InputSignal input;
  /// Measurement noise: the standard deviation of the Gaussian noise v added to each output
  /// (size p), y = Cx + v being what the observer sees. Empty: no noise. The noise is piecewise
  /// constant: one draw per interval of noise_dt from t = 0 (the continuous observer; the
  /// integrator restarts at every jump, so the run stays deterministic and accurate), or one
  /// draw per sample period, held with y (the discrete observer).
  Vec noise_sigma;
  /// The continuous observer's noise interval [s]; 0: output_dt. Must be 0 with sample_time > 0.
  double noise_dt = 0.0;
  std::uint64_t noise_seed = 1;   ///< gaussian_noise(): the same seed, the same noise
  bool has_noise() const { return noise_sigma.size() != 0; }
  /// Sample period T [s] of the discrete observer (docs/design.md §12); 0: the continuous observer.
  /// When > 0 the plant runs in continuous time with u held over each period, the observer is
  /// the discrete map (discrete_observer.hpp), and the samples are t = kT (output_dt is unused).
  double sample_time = 0.0;
  DiscreteMethod method = DiscreteMethod::Euler;  ///< discretisation of the observer (sample_time > 0)
  void validate(int n) const;
};

struct SimulationResult {
  std::string message = "simulate() was not called.";
  std::vector<double> t;
  std::vector<Vec> x, xhat;           ///< sampled at output_dt (the sample period T when discrete)
  /// The input and the measured output y = Cx + v (v: the noise, zero without) at each sample:
  /// the log that `tsobs estimate` replays.
  std::vector<Vec> u, y;
  /// What was integrated as the plant: "the plant file's x' = A(x)x + B(x)u", ...
  std::string plant;
  Vec relative_error;                 ///< Eq 37 per state: ‖x_i − x̂_i‖₂ / ‖x_i‖₂ over the horizon
  Vec final_error;                    ///< |e_i(t_end)|
  Vec rms_error;                      ///< per state
  /// Slope of −log‖e‖ (least squares) over the samples from t = 0 until ‖e‖ first falls to the
  /// noise floor `decay_fit_floor` (later samples are noise around the floor); NaN when fewer
  /// than 3 samples qualify. Positive for a decaying error: compare with certified_alpha.
  double empirical_decay_rate = 0.0;
  /// max(1e3·ε·scale, 10·(abs_tol + rel_tol·scale)), scale = max(max_t ‖x‖, ‖e(0)‖): below it
  /// ‖e‖ is integration noise, not error dynamics.
  double decay_fit_floor = 0.0;
  double decay_fit_t0 = 0.0, decay_fit_t1 = 0.0;  ///< time window of the samples used in the fit
  double certified_alpha = 0.0;
  double cond_P = 0.0;                ///< cond(P) of the gains file (envelope √cond(P)‖e(0)‖e^{−αt})
  /// Share of the samples with the plant state x inside the domain (NaN: the model has none).
  double time_in_domain = 1.0;
  /// Same for the estimate x̂ (its premises are clipped to their bounds outside).
  double estimate_time_in_domain = 1.0;
  double first_exit_time = -1.0;      ///< first sample time the plant was outside the domain (−1: never)
  double estimate_first_exit_time = -1.0;  ///< same for the estimate x̂
  /// Measurement noise (SimulationSettings::noise_sigma non-empty): the largest ‖v‖ over the
  /// horizon, and the sample standard deviation of the noise per output.
  double noise_max = 0.0;
  Vec noise_std;
  /// The continuous observer with noise: ‖e‖_P = sqrt(eᵀPe) obeys w' <= −αw + g‖v‖,
  /// g = max_i ‖P^{1/2} G_i‖₂, when the certified V' <= −2αV holds along the run (the observer
  /// proved, plant and estimate in the domain) and the premises do not see the noise (estimated
  /// premises, or dmvt). Then ‖e(t)‖_P <= e^{−αt}‖e(0)‖_P + (1 − e^{−αt})·g·noise_max/α, and the
  /// error settles in the ball ‖e‖ <= noise_ball = g·noise_max / (α·sqrt(λ_min(P))). NaN when it
  /// does not apply (α = 0, measured premises, no noise, the discrete observer: see
  /// noise_bound_note).
  double noise_ball = std::numeric_limits<double>::quiet_NaN();
  /// max over the samples of ‖e_k‖_P over that bound (<= 1: the run obeys it); NaN as above.
  double noise_envelope_ratio = std::numeric_limits<double>::quiet_NaN();
  std::string noise_bound_note;  ///< why noise_ball is NaN, when it is
  int steps = 0, rejected_steps = 0;
  bool finite = true;                 ///< false when the integration blew up (then it stops)
};

/// Simulates plant and observer. The observer: x̂' = Σ h_i(ẑ)(A_i x̂ + B_i u + G_i(y − ŷ)) with
/// premises on the estimate, ẑ = z(x̂) (memberships clipped to the premise bounds); when the
/// model's premises are measured (TSModel::premises_measured) they are taken from the output,
/// ẑ = z(x̂ + C⁺(y − Cx̂)) = z(x), the case `nominal` proves. For dmvt (one common gain)
/// x̂' = f(x̂, u) + G(y − ŷ). The plant is model.plant->f, or the T-S model itself when it has no
/// plant but linear premises (or one rule).
/// Throws std::invalid_argument when the model has no plant and no linear premises.
SimulationResult simulate(const TSModel& model, const GainsFile& gains, const SimulationSettings& s);

void write_csv(const std::string& path, const TSModel& model, const SimulationResult& r);

enum class PlotFormat { Png, Pdf, Svg };
/// The format of a plot file by its extension: .png, .pdf or .svg (any case). Throws
/// std::invalid_argument starting with `field` for any other name.
PlotFormat plot_format(const std::string& path, const std::string& field);
/// Estimate vs true and error per state (the paper's Figs 5–9) and ‖e(t)‖ on a log scale with
/// the certified envelope e^{−αt}, via gnuplot (pngcairo or png, pdfcairo, svg: by plot_format),
/// written to a temporary file and renamed. Throws std::invalid_argument for an unknown
/// extension, std::runtime_error when gnuplot fails.
void plot_simulation(const std::string& path, const TSModel& model, const SimulationResult& r);

struct MonteCarloResult {
  int runs = 0;
  /// ‖e(t_end)‖ <= converge_ratio · ‖e(0)‖ (+ the run's noise_ball with noise, when it applies)
  /// and finite.
  int converged = 0;
  double share_converged = 0.0;
  double worst_final_error = 0.0;  ///< max ‖e(t_end)‖ (∞ when a run blew up)
  double converge_ratio = 1e-2;
  int blown_up = 0;           ///< runs that stopped with non-finite or huge states
};
/// `runs` simulations with e(0) uniform in [−error_scale, error_scale] per state (std::mt19937_64
/// seeded with `seed`), everything else from `s`; with noise each run draws its own noise seed
/// from the same generator, after its e(0).
MonteCarloResult monte_carlo(const TSModel& model, const GainsFile& gains, const SimulationSettings& s,
                             int runs, double error_scale, std::uint64_t seed, double converge_ratio = 1e-2);

/// Adaptive Dormand–Prince 5(4) (Dormand & Prince 1980; Hairer, Nørsett & Wanner, Solving ODE I,
/// §II.4–5) with the mixed error norm sqrt(mean((err_i / (abs_tol + rel_tol·max(|y_i|, |y_new_i|)))²))
/// and the step control h ← h·min(5, max(0.2, 0.9·err^{−1/5})). Steps are shortened to land exactly
/// on every sample time.
struct OdeSettings {
  double rel_tol = 1e-8;
  double abs_tol = 1e-10;
  double max_step = 0.1;       ///< > 0
  double initial_step = 0.0;   ///< 0: chosen from the tolerances and f(t0, y0)
  long max_steps = 10'000'000; ///< accepted + rejected steps before giving up
  void validate() const;
};
struct OdeResult {
  std::vector<double> t;       ///< the sample times reached
  std::vector<Vec> y;          ///< y at those times
  int steps = 0, rejected_steps = 0;
  bool completed = false;      ///< reached the last sample time
  bool finite = true;          ///< false when y became non-finite or `stop` asked to stop
  std::string message;
};
/// Integrates y' = f(t, y) from (t0, y0) through the increasing `sample_times` (>= t0).
/// `stop(t, y)`, when given, is called at every accepted step; returning true ends the run with
/// finite = false (used for blow-up detection).
OdeResult integrate_dopri45(const std::function<Vec(double, const Vec&)>& f, double t0, const Vec& y0,
                            const std::vector<double>& sample_times, const OdeSettings& settings,
                            const std::function<bool(double, const Vec&)>& stop = {});

/// integrate_dopri45 for an f that is smooth between the sample times but may jump at them:
/// f(t, y, k) is evaluated on piece k, [sample_times[k−1], sample_times[k]] (piece 0 starts at
/// t0), ends included: every step stays within one piece, and after landing on a sample the first
/// stage is evaluated anew on the next piece instead of being reused (no FSAL across a jump).
OdeResult integrate_dopri45_piecewise(const std::function<Vec(double, const Vec&, std::size_t)>& f, double t0,
                                      const Vec& y0, const std::vector<double>& sample_times,
                                      const OdeSettings& settings,
                                      const std::function<bool(double, const Vec&)>& stop = {});

/// Eq 37: ‖x_i − x̂_i‖₂ / ‖x_i‖₂ per state over the samples (NaN for a state that is zero throughout).
Vec relative_error_eq37(const std::vector<Vec>& x, const std::vector<Vec>& xhat);

}  // namespace tsobs::verify
