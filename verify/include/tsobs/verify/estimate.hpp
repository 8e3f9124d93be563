#pragma once
// `tsobs estimate`: the discrete observer (discrete_observer.hpp) run on logged data
// (log_csv.hpp), docs/design.md §12. Row k's estimate is x̂_k, the estimate of the state at t_k
// before that row's u_k and y_k are used; x̂_{k+1} = step(x̂_k, u_k, y_k).

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/verify/discrete_observer.hpp"
#include "tsobs/verify/log_csv.hpp"
#include "tsobs/verify/simulate.hpp"

#include <limits>
#include <string>
#include <vector>

namespace tsobs::verify {

struct EstimateSettings {
  DiscreteMethod method = DiscreteMethod::Euler;
  /// x̂_0; empty: zero.
  Vec xhat0;
  /// Throws std::invalid_argument naming the field (x̂_0 of the wrong size or not finite).
  void validate(int n) const;
};

struct EstimateResult {
  std::string message = "estimate() was not called.";
  double sample_time = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> t;
  std::vector<Vec> xhat;            ///< x̂_k per row
  std::vector<int> state_columns;   ///< the model states the log has (their true values)
  std::vector<Vec> x;               ///< those true states per row, as logged
  std::vector<Vec> error;           ///< e = x − x̂ for those states, per row
  Vec final_error;                  ///< |e| at the last row, per logged state
  Vec rms_error;                    ///< per logged state
  /// Share of the rows with x̂ inside the model's domain (NaN: the model has none).
  double estimate_time_in_domain = std::numeric_limits<double>::quiet_NaN();
  bool finite = true;               ///< false when x̂ became non-finite or > 1e12 (then it stops)
};

/// Throws std::invalid_argument for a gains file of another model, or settings that do not fit.
EstimateResult estimate(const TSModel& model, const GainsFile& gains, const SampleLog& log, const EstimateSettings& s);

/// t, NAME_hat per state, e_NAME per logged state, at round-trip precision (%.17g), atomically.
void write_estimate_csv(const std::string& path, const TSModel& model, const EstimateResult& r);
/// The run as a simulation result for the plots of simulate.hpp: x̂ per state, and the true
/// states where the log has them (NaN elsewhere, which the plot leaves out).
SimulationResult as_simulation_result(const TSModel& model, const GainsFile& gains, const EstimateResult& r);

}  // namespace tsobs::verify
