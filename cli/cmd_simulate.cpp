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
#include <optional>
#include <sstream>

namespace tsobs::cli {
namespace {

struct SimulateOptions {
  std::string model_path, gains_path, csv, plot;
  std::vector<std::string> input;  ///< --input: one expression of t per input, or NAME=EXPR
  std::string input_csv;           ///< --input-csv FILE: t, u_NAME
  std::string input_interp = "zoh";
  std::vector<double> noise;       ///< --noise: sigma per output, or one for all
  std::optional<double> noise_dt;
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

std::string join_names(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::string join_values(const Vec& v) {
  std::string s;
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + fmt(v(i), 4);
  return s;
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
  if (o.monte_carlo < 0) throw std::invalid_argument("--monte-carlo: expected N >= 0");
  if (!(o.mc_scale > 0.0) || !std::isfinite(o.mc_scale)) throw std::invalid_argument("--mc-scale: expected a finite number > 0");

  // The input: expressions of t, a CSV profile, or the paper's sin(pi t).
  if (!o.input.empty())
    s.input = verify::input_from_expressions(model, o.input, "--input");
  else if (!o.input_csv.empty())
    s.input = verify::input_from_csv(model, o.input_csv, verify::parse_interpolation(o.input_interp, "--input-interp"),
                                     s.t_end, "--input-csv");
  else
    s.input = verify::default_input(model);
  // Measurement noise: one sigma per output, or one for all.
  if (!o.noise.empty()) {
    const int p = model.p();
    if (static_cast<int>(o.noise.size()) != 1 && static_cast<int>(o.noise.size()) != p)
      throw std::invalid_argument("--noise: expected one standard deviation for every output or " + std::to_string(p) +
                                  " (one per output: " + join_names(verify::output_names(model)) + "), got " +
                                  std::to_string(o.noise.size()));
    s.noise_sigma = Vec(p);
    for (int j = 0; j < p; ++j) {
      const double v = o.noise[o.noise.size() == 1 ? 0 : static_cast<std::size_t>(j)];
      if (!(std::isfinite(v) && v >= 0.0))
        throw std::invalid_argument("--noise: value " + std::to_string(o.noise.size() == 1 ? 1 : j + 1) +
                                    " is not a standard deviation (expected a finite number >= 0), got " + fmt(v));
      s.noise_sigma(j) = v;
    }
    s.noise_seed = o.seed;
  }
  if (o.noise_dt) {
    if (o.noise.empty()) throw std::invalid_argument("--noise-dt: needs --noise");
    if (o.sampling.sample_time)
      throw std::invalid_argument("--noise-dt: with --sample-time the noise is drawn once per sample period (the "
                                  "discrete observer reads y once per period); omit --noise-dt");
    s.noise_dt = *o.noise_dt;
  }
  s.validate(model.n());

  if (!o.csv.empty()) check_output_path(o.csv, "--csv");
  if (!o.plot.empty()) check_plot_path(o.plot, "--plot");
  const verify::SimulationResult r = verify::simulate(model, g, s);
  if (!o.csv.empty()) verify::write_csv(o.csv, model, r);
  if (!o.plot.empty()) {
    // The continuous envelope e^{−αt} does not bound the sampled observer, whose error settles in
    // the ball of the plant's motion between samples (docs/design.md §12.3): not drawn then.
    verify::SimulationResult shown = r;
    if (o.sampling.sample_time) shown.certified_alpha = 0.0;
    verify::plot_simulation(o.plot, model, shown);
  }
  verify::MonteCarloResult mc;
  if (o.monte_carlo > 0) mc = verify::monte_carlo(model, g, s, o.monte_carlo, o.mc_scale, o.seed);

  const bool left = std::isfinite(r.time_in_domain) && r.time_in_domain < 1.0;
  const bool estimate_left = std::isfinite(r.estimate_time_in_domain) && r.estimate_time_in_domain < 1.0;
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
    j["estimate_first_exit_time"] = r.estimate_first_exit_time;
    j["plant"] = r.plant;
    j["input"] = s.input.description;
    if (s.has_noise())
      j["noise"] = {{"sigma", vec_json(s.noise_sigma)},
                    {"sample_std", vec_json(r.noise_std)},
                    {"max_norm", json_number(r.noise_max)},
                    {"interval", o.sampling.sample_time ? *o.sampling.sample_time : (s.noise_dt > 0.0 ? s.noise_dt : s.output_dt)},
                    {"seed", o.seed},
                    {"ball", json_number(r.noise_ball)},
                    {"envelope_ratio", json_number(r.noise_envelope_ratio)},
                    {"ball_note", r.noise_bound_note}};
    else
      j["noise"] = nullptr;
    j["steps"] = r.steps;
    j["rejected_steps"] = r.rejected_steps;
    if (o.monte_carlo > 0)
      j["monte_carlo"] = {{"runs", mc.runs}, {"converged", mc.converged}, {"share_converged", mc.share_converged},
                          {"worst_final_error", json_number(mc.worst_final_error)}, {"blown_up", mc.blown_up}};
    if (!sampled_json.is_null()) j.update(sampled_json);  // only with --sample-time (update(null) throws)
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "Simulation of " << model.name << " with " << o.gains_path << " (condition " << g.condition << "), "
              << fmt(s.t_end) << " s, " << r.steps << " steps (" << r.rejected_steps << " rejected)\n";
    std::cout << "  plant: " << r.plant << "\n";
    std::cout << "  input: " << s.input.description << "\n";
    if (s.has_noise()) {
      std::cout << "  noise: Gaussian on the measured output, sigma = " << join_values(s.noise_sigma)
                << " (sample std " << join_values(r.noise_std) << "), one draw per "
                << (o.sampling.sample_time ? "sample period" : fmt(s.noise_dt > 0.0 ? s.noise_dt : s.output_dt) + " s")
                << ", seed " << o.seed << "; the observer and the CSV's y columns see y = Cx + v\n";
    }
    if (!r.message.empty()) std::cout << "  " << r.message << "\n";
    std::cout << "  state      Eq37 rel.err   final |e|      RMS e\n";
    for (int i = 0; i < model.n(); ++i) {
      char line[160];
      std::snprintf(line, sizeof line, "  %-8s  %12.4g  %12.4g  %12.4g\n", model.states[i].c_str(),
                    r.relative_error.size() ? r.relative_error(i) : std::nan(""), r.final_error.size() ? r.final_error(i) : std::nan(""),
                    r.rms_error.size() ? r.rms_error(i) : std::nan(""));
      std::cout << line;
    }
    if (std::isfinite(r.empirical_decay_rate))
      std::cout << "  empirical decay rate of ||e|| " << fmt(r.empirical_decay_rate, 4) << " 1/s (fit over t in ["
                << fmt(r.decay_fit_t0, 3) << ", " << fmt(r.decay_fit_t1, 3) << "]) against the certified alpha "
                << fmt(r.certified_alpha, 4) << "\n";
    else
      std::cout << "  empirical decay rate of ||e||: n/a (fewer than 3 samples from t = 0 with ||e|| above the floor "
                << fmt(r.decay_fit_floor, 4) << (s.has_noise() ? ", 3x the noise's level of ||e||" : "")
                << ") against the certified alpha " << fmt(r.certified_alpha, 4) << "\n";
    if (!std::isfinite(r.time_in_domain)) {
      std::cout << "  the model has no design domain: nothing to check the trajectory against\n";
    } else {
      if (left)
        std::cout << "  WARNING: the plant LEFT the design domain at t = " << fmt(r.first_exit_time, 4)
                  << " s and spent only " << fmt(100.0 * r.time_in_domain, 3)
                  << " % of the horizon inside it: the design's guarantee does not cover the rest.\n";
      if (estimate_left)
        std::cout << "  WARNING: the estimate LEFT the design domain at t = " << fmt(r.estimate_first_exit_time, 4)
                  << " s and spent only " << fmt(100.0 * r.estimate_time_in_domain, 3)
                  << " % of the horizon inside it: its premises are clipped to their bounds there, and the guarantee "
                     "needs plant and estimate inside.\n";
      if (!left && !estimate_left) std::cout << "  plant and estimate stayed inside the design domain throughout\n";
    }
    if (s.has_noise() && !o.sampling.sample_time) {
      std::cout << "  the guarantee is e -> 0 without noise; with noise the error settles in a ball: ";
      if (std::isfinite(r.noise_ball))
        std::cout << "||e|| <= R = g max||v|| / (alpha sqrt(lambda_min P)) = " << fmt(r.noise_ball, 4)
                  << " (max ||v|| = " << fmt(r.noise_max, 4) << "), valid where the certificate proves the observer "
                  << "and plant and estimate stay in the domain; ||e(t)||_P against e^(-alpha t)||e(0)||_P + "
                     "(1 - e^(-alpha t)) R_P: worst ratio "
                  << fmt(r.noise_envelope_ratio, 4)
                  << (r.noise_envelope_ratio <= 1.0 ? " (<= 1: the run obeys it)"
                                                    : " (> 1: the run is not covered: see tsobs verify's observer "
                                                      "guarantee, and the domain)")
                  << "\n";
      else
        std::cout << "no bound here (" << r.noise_bound_note << ")\n";
    } else if (s.has_noise()) {
      std::cout << "  the guarantee is e -> 0 without noise; with noise the error settles in a ball, which the "
                   "sample-period report below includes (the noise enters the defect d_k)\n";
    }
    if (o.monte_carlo > 0)
      std::cout << "  Monte Carlo: " << mc.converged << " of " << mc.runs << " runs converged (||e(T)|| <= "
                << fmt(mc.converge_ratio) << " ||e(0)||"
                << (s.has_noise() ? std::isfinite(r.noise_ball) ? " + the run's noise ball R" : " (with noise: no ball applies)"
                                  : "")
                << "; e(0) uniform in +-" << fmt(o.mc_scale) << ", seed " << o.seed
                << (s.has_noise() ? ", each run its own noise" : "") << "), worst final error "
                << fmt(mc.worst_final_error, 4) << ", blown up " << mc.blown_up << "\n";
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
  app.add_option("--t-end", o->t_end, "Horizon [s]")->check(finite_number("the horizon in seconds", 0.0, true));
  app.add_option("--x0", o->x0, "Plant initial state, one value per state, separated by spaces or commas (default: at rest)")
      ->expected(-1)
      ->delimiter(',');
  app.add_option("--error0", o->error0, "Initial estimation error e(0) = x(0) - xhat(0), one value per state, "
                                        "separated by spaces or commas (default 0.1 on every state)")
      ->expected(-1)
      ->delimiter(',');
  CLI::Option* input =
      app.add_option("--input", o->input,
                     "Input u(t): one expression of t per input in the model's order, or NAME=EXPR for each (e.g. "
                     "\"0.5*sin(2*t)\"; numbers, pi, + - * / ^, sin cos tan exp log sqrt abs tanh; write one that "
                     "starts with '-' as --input=-EXPR). Default: sin(pi t) on every input")
          ->expected(-1);
  CLI::Option* input_csv = app.add_option("--input-csv", o->input_csv,
                                          "Input u(t) from a CSV with columns t and u_<input> (the log format of "
                                          "estimate; a simulate --csv file works), rows covering [0, t-end]")
                               ->check(CLI::ExistingFile)
                               ->excludes(input);
  app.add_option("--input-interp", o->input_interp,
                 "Between the rows of --input-csv: zoh (zero-order hold: u_k holds until the next row) | linear")
      ->needs(input_csv);
  CLI::Option* noise =
      app.add_option("--noise", o->noise,
                     "Gaussian measurement noise on y: one standard deviation for every output, or one per output "
                     "(spaces or commas), seeded by --seed; the observer and the CSV's y columns see y = Cx + v")
          ->expected(-1)
          ->delimiter(',');
  app.add_option("--noise-dt", o->noise_dt,
                 "Continuous observer: the noise is piecewise constant, one draw per interval of this length [s] "
                 "(default: the 0.01 s output sampling); with --sample-time it is one draw per period")
      ->check(finite_number("the noise interval in seconds", 0.0, true))
      ->needs(noise);
  app.add_option("--csv", o->csv, "Write t, x, xhat, e (and u_, y_ columns: a log for estimate) as CSV");
  app.add_option("--plot", o->plot, "Write the plots; the format by the extension: .png, .pdf or .svg");
  app.add_option("--monte-carlo", o->monte_carlo, "Number of Monte Carlo runs over initial errors")
      ->check(integer_at_least("the number of runs", 0));
  app.add_option("--mc-scale", o->mc_scale, "Monte Carlo: e(0) uniform in +-scale per state")
      ->check(finite_number("the Monte Carlo scale", 0.0, true));
  app.add_option("--seed", o->seed, "Seed of the Monte Carlo initial errors and of the noise")
      ->check(integer_at_least("the seed", 0));
  app.add_flag("--json", o->json, "Print one JSON object");
  add_sample_time_options(app, o->sampling,
                          "Run the observer as the discrete map of this sample period [s], u and y held over each "
                          "period (the plant stays continuous, its input held too); one CSV row per sample");
  return [o] { return run_simulate(*o); };
}

}  // namespace tsobs::cli
