// `tsobs estimate`: the discrete observer on logged data (docs/design.md §12); see estimate.hpp.
#include "tsobs/verify/estimate.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/model/model_file.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace tsobs::verify {

namespace {
/// An estimate beyond this has blown up (as in the simulation: no plant of interest lives at 1e12).
constexpr double kBlowUp = 1e12;
}  // namespace

void EstimateSettings::validate(int n) const {
  if (xhat0.size() != 0 && xhat0.size() != n)
    throw std::invalid_argument("xhat0: " + std::to_string(xhat0.size()) + " values, the model has " + std::to_string(n) +
                                " states");
  if (!xhat0.allFinite()) throw std::invalid_argument("xhat0: has non-finite entries");
}

EstimateResult estimate(const TSModel& model, const GainsFile& gains, const SampleLog& log, const EstimateSettings& s) {
  model.validate();
  const int n = model.n();
  s.validate(n);
  if (!gains.model_fingerprint.empty() && gains.model_fingerprint != model_fingerprint(model))
    throw GainsFileError("model_fingerprint: the gains file was designed for model " + gains.model_fingerprint + " ('" +
                         gains.model_name + "'), this model is " + model_fingerprint(model) + " ('" + model.name + "')");
  const std::size_t samples = log.t.size();
  if (samples == 0 || log.u.size() != samples || log.y.size() != samples ||
      (!log.state_columns.empty() && log.x.size() != samples))
    throw std::invalid_argument("log: " + std::to_string(samples) + " times, " + std::to_string(log.u.size()) + " inputs, " +
                                std::to_string(log.y.size()) + " outputs, " + std::to_string(log.x.size()) +
                                " state rows: not one of each per sample");
  const DiscreteObserver observer(model, gains, log.sample_time, s.method);
  EstimateResult r;
  r.sample_time = log.sample_time;
  r.state_columns = log.state_columns;
  Vec xhat = s.xhat0.size() == n ? s.xhat0 : Vec::Zero(n);
  const Eigen::Index ns = static_cast<Eigen::Index>(log.state_columns.size());
  Vec sq = Vec::Zero(ns);
  int in_domain = 0;
  for (int k = 0; k < log.rows(); ++k) {
    r.t.push_back(log.t[static_cast<std::size_t>(k)]);
    r.xhat.push_back(xhat);
    Vec e(ns);
    const Vec xs = ns > 0 ? log.x[static_cast<std::size_t>(k)] : Vec();
    for (Eigen::Index j = 0; j < ns; ++j) e(j) = xs(j) - xhat(log.state_columns[static_cast<std::size_t>(j)]);
    r.error.push_back(e);
    r.x.push_back(xs);
    sq += e.cwiseAbs2();
    if (model.domain) in_domain += model.domain->contains(xhat);
    if (!xhat.allFinite() || xhat.norm() > kBlowUp) {
      r.finite = false;
      break;
    }
    if (k + 1 < log.rows()) xhat = observer.step(xhat, log.u[static_cast<std::size_t>(k)], log.y[static_cast<std::size_t>(k)]);
  }
  const double rows = static_cast<double>(r.t.size());
  r.final_error = r.error.back().cwiseAbs();
  r.rms_error = (sq / rows).cwiseSqrt();
  if (model.domain) r.estimate_time_in_domain = in_domain / rows;
  r.message = std::string(r.finite ? "ran " : "STOPPED (the estimate blew up: non-finite or > 1e12) after ") +
              std::to_string(r.t.size()) + " of " + std::to_string(log.rows()) + " samples of " + fmt(log.sample_time, 6) +
              " s (" + to_string(s.method) + " observer, condition " + gains.condition + ")";
  if (ns > 0) {
    double worst = 0.0;
    for (Eigen::Index j = 0; j < ns; ++j) worst = std::max(worst, r.final_error(j));
    r.message += "; the log has " + std::to_string(ns) + " of the " + std::to_string(n) +
                 " states: final max |e| = " + fmt(worst, 4);
  }
  return r;
}

void write_estimate_csv(const std::string& path, const TSModel& model, const EstimateResult& r) {
  std::string text = "t";
  for (const auto& s : model.states) text += "," + s + "_hat";
  for (int j : r.state_columns) text += ",e_" + model.states[static_cast<std::size_t>(j)];
  text += "\n";
  char buf[40];
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%.17g", r.t[k]);
    text += buf;
    for (const Vec* v : {&r.xhat[k], &r.error[k]})
      for (Eigen::Index i = 0; i < v->size(); ++i) {
        std::snprintf(buf, sizeof buf, ",%.17g", (*v)(i));
        text += buf;
      }
    text += "\n";
  }
  write_text_file_atomic(path, text);
}

SimulationResult as_simulation_result(const TSModel& model, const GainsFile& gains, const EstimateResult& r) {
  SimulationResult s;
  s.message = r.message;
  s.t = r.t;
  s.xhat = r.xhat;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    Vec x = Vec::Constant(model.n(), nan);
    for (std::size_t j = 0; j < r.state_columns.size(); ++j)
      x(r.state_columns[j]) = r.x[k](static_cast<Eigen::Index>(j));
    s.x.push_back(x);
  }
  // No continuous envelope e^{−αt}: it does not bound the discrete observer, whose error settles in
  // the ball of the plant's motion between samples (docs/design.md §12.3).
  s.certified_alpha = 0.0;
  s.cond_P = gains.cond_P;
  s.first_exit_time = -1.0;
  s.finite = r.finite;
  return s;
}

}  // namespace tsobs::verify
