// tsobs simulate MODEL GAINS: nonlinear plant with the fuzzy observer (docs/design.md §6.4–5):
// CSV, plots (the paper's Figs 5–9 and ‖e(t)‖ against the certified envelope), Eq 37 errors,
// the empirical decay rate, the time spent inside the design domain, Monte Carlo.
#include "commands.hpp"
#include "design_options.hpp"
#include "print.hpp"
#include "sample_period_report.hpp"

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/simulate.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>

namespace tsobs::cli {
namespace {

struct SimulateOptions {
  std::string model_path, gains_path, csv, plot;
  double t_end = 20.0;
  std::vector<double> x0, error0;
  int monte_carlo = 0;
  double mc_scale = 0.5;
  std::uint64_t seed = 1;
  bool json = false;
  SampleTimeOptions sampling;  ///< --sample-time: the discrete observer (docs/design.md §12)
};

Vec to_vec(const std::vector<double>& v, int n, const char* flag) {
  if (v.empty()) return Vec();
  if (static_cast<int>(v.size()) != n)
    throw std::invalid_argument(std::string(flag) + ": expected " + std::to_string(n) + " values (one per state), got " +
                                std::to_string(v.size()));
  Vec out(n);
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) throw std::invalid_argument(std::string(flag) + ": value " + std::to_string(i + 1) + " is not finite");
    out(i) = v[i];
  }
  return out;
}

nlohmann::json vec_json(const Vec& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(json_number(v(i)));
  return a;
}

int run_simulate(const SimulateOptions& o) {
  const TSModel model = load_model_file(o.model_path);
  const GainsFile g = load_gains_file(o.gains_path);
  if (!g.model_fingerprint.empty() && g.model_fingerprint != model_fingerprint(model))
    throw std::invalid_argument("GAINS: the gains file was designed for another model (fingerprint " +
                                g.model_fingerprint + ", this model is " + model_fingerprint(model) + ")");
  g.validate(model.n(), model.p(), model.rules());
  verify::SimulationSettings s;
  if (!(o.t_end > 0.0) || !std::isfinite(o.t_end)) throw std::invalid_argument("--t-end: expected a finite time > 0");
  s.t_end = o.t_end;
  s.x0 = to_vec(o.x0, model.n(), "--x0");
  s.error0 = to_vec(o.error0, model.n(), "--error0");
  if (o.sampling.sample_time) {
    s.sample_time = *o.sampling.sample_time;
    s.method = method_of(o.sampling);
  }
  s.validate(model.n());
  if (o.monte_carlo < 0) throw std::invalid_argument("--monte-carlo: expected N >= 0");
  if (!(o.mc_scale > 0.0) || !std::isfinite(o.mc_scale)) throw std::invalid_argument("--mc-scale: expected a finite number > 0");

  if (!o.csv.empty()) check_output_path(o.csv, "--csv");
  if (!o.plot.empty()) check_output_path(o.plot, "--plot");
  const verify::SimulationResult r = verify::simulate(model, g, s);
  if (!o.csv.empty()) verify::write_csv(o.csv, model, r);
  if (!o.plot.empty()) {
    // The continuous envelope e^{−αt} does not bound the sampled observer, whose error settles in
    // the ball of the plant's motion between samples (docs/design.md §12.3): not drawn then.
    verify::SimulationResult shown = r;
    if (o.sampling.sample_time) shown.certified_alpha = 0.0;
    verify::plot_png(o.plot, model, shown);
  }
  verify::MonteCarloResult mc;
  if (o.monte_carlo > 0) mc = verify::monte_carlo(model, g, s, o.monte_carlo, o.mc_scale, o.seed);

  const bool left = std::isfinite(r.time_in_domain) && r.time_in_domain < 1.0;
  std::ostringstream sampled;
  nlohmann::json sampled_json;
  if (o.sampling.sample_time && !r.t.empty())
    report_sampled_run(sampled, sampled_json, model, g, verify::DiscreteObserver(model, g, s.sample_time, s.method), r.x,
                       r.xhat, r.u, r.y);
  if (o.json) {
    nlohmann::json j;
    j["finite"] = r.finite;
    j["message"] = r.message;
    j["t_end"] = r.t.empty() ? 0.0 : r.t.back();
    j["relative_error"] = vec_json(r.relative_error);
    j["final_error"] = vec_json(r.final_error);
    j["rms_error"] = vec_json(r.rms_error);
    j["empirical_decay_rate"] = json_number(r.empirical_decay_rate);
    j["certified_alpha"] = r.certified_alpha;
    j["time_in_domain"] = json_number(r.time_in_domain);
    j["estimate_time_in_domain"] = json_number(r.estimate_time_in_domain);
    j["first_exit_time"] = r.first_exit_time;
    j["steps"] = r.steps;
    j["rejected_steps"] = r.rejected_steps;
    if (o.monte_carlo > 0)
      j["monte_carlo"] = {{"runs", mc.runs}, {"converged", mc.converged}, {"share_converged", mc.share_converged},
                          {"worst_final_error", json_number(mc.worst_final_error)}, {"blown_up", mc.blown_up}};
    j.update(sampled_json);
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "Simulation of " << model.name << " with " << o.gains_path << " (condition " << g.condition
              << "), u = sin(pi t), " << fmt(s.t_end) << " s, " << r.steps << " steps (" << r.rejected_steps
              << " rejected)\n";
    if (!r.message.empty()) std::cout << "  " << r.message << "\n";
    std::cout << "  state      Eq37 rel.err   final |e|      RMS e\n";
    for (int i = 0; i < model.n(); ++i) {
      char line[160];
      std::snprintf(line, sizeof line, "  %-8s  %12.4g  %12.4g  %12.4g\n", model.states[i].c_str(),
                    r.relative_error.size() ? r.relative_error(i) : std::nan(""), r.final_error.size() ? r.final_error(i) : std::nan(""),
                    r.rms_error.size() ? r.rms_error(i) : std::nan(""));
      std::cout << line;
    }
    std::cout << "  empirical decay rate of ||e|| " << fmt(r.empirical_decay_rate, 4) << " 1/s (fit over t in ["
              << fmt(r.decay_fit_t0, 3) << ", " << fmt(r.decay_fit_t1, 3) << "]) against the certified alpha "
              << fmt(r.certified_alpha, 4) << "\n";
    if (!std::isfinite(r.time_in_domain)) {
      std::cout << "  the model has no design domain: nothing to check the trajectory against\n";
    } else if (left) {
      std::cout << "  WARNING: the trajectory LEFT the design domain at t = " << fmt(r.first_exit_time, 4)
                << " s and spent only " << fmt(100.0 * r.time_in_domain, 3)
                << " % of the horizon inside it: the design's guarantee does not cover the rest.\n";
    } else {
      std::cout << "  the trajectory stayed inside the design domain throughout\n";
    }
    if (o.monte_carlo > 0)
      std::cout << "  Monte Carlo: " << mc.converged << " of " << mc.runs << " runs converged (||e(T)|| <= "
                << fmt(mc.converge_ratio) << " ||e(0)||; e(0) uniform in +-" << fmt(o.mc_scale) << ", seed " << o.seed
                << "), worst final error " << fmt(mc.worst_final_error, 4) << ", blown up " << mc.blown_up << "\n";
    std::cout << sampled.str();
    if (!o.csv.empty()) std::cout << "  CSV: " << o.csv << "\n";
    if (!o.plot.empty()) std::cout << "  plot: " << o.plot << "\n";
  }
  return r.finite ? kExitOk : kExitNotVerified;
}

}  // namespace

Runner add_simulate(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  add_model_and_gains(app, o->model_path, o->gains_path);
  app.add_option("--t-end", o->t_end, "Horizon [s]");
  app.add_option("--x0", o->x0, "Plant initial state, one value per state (default: at rest)")->expected(-1);
  app.add_option("--error0", o->error0, "Initial estimation error e(0) = x(0) - xhat(0), one value per state "
                                        "(default 0.1 on every state)")->expected(-1);
  app.add_option("--csv", o->csv, "Write t, x, xhat, e as CSV");
  app.add_option("--plot", o->plot, "Write the plots as PNG");
  app.add_option("--monte-carlo", o->monte_carlo, "Number of Monte Carlo runs over initial errors");
  app.add_option("--mc-scale", o->mc_scale, "Monte Carlo: e(0) uniform in +-scale per state");
  app.add_option("--seed", o->seed, "Monte Carlo seed")->check(integer_at_least("the seed", 0));
  app.add_flag("--json", o->json, "Print one JSON object");
  add_sample_time_options(app, o->sampling,
                          "Run the observer as the discrete map of this sample period [s], u and y held over each "
                          "period (the plant stays continuous, its input held too); one CSV row per sample");
  return [o] { return run_simulate(*o); };
}

}  // namespace tsobs::cli
