// tsobs estimate MODEL GAINS --data LOG.csv: the discrete observer of docs/design.md §12 run on
// logged data (verify/log_csv.hpp: t, u_NAME, y_NAME, optionally the true states). Writes the
// estimate per sample (NAME_hat, and e_NAME where the log has the state NAME). Exit 0 when the
// estimate stayed finite, 1 when it blew up, 2 for bad input (the log's errors name row and column).
#include "commands.hpp"
#include "design_options.hpp"
#include "print.hpp"
#include "sample_period_report.hpp"

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/estimate.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>

namespace tsobs::cli {
namespace {

struct EstimateOptions {
  std::string model_path, gains_path, data, csv, plot;
  SampleTimeOptions sampling;
  std::vector<double> xhat0;
  std::vector<std::string> map;
  bool json = false;
};

std::map<std::string, std::string> parse_map(const std::vector<std::string>& items) {
  std::map<std::string, std::string> out;
  for (const std::string& it : items) {
    const auto eq = it.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == it.size())
      throw std::invalid_argument("--map: expected COLUMN=NAME_IN_THE_LOG (e.g. u_u=torque), got '" + it + "'");
    if (!out.emplace(it.substr(0, eq), it.substr(eq + 1)).second)
      throw std::invalid_argument("--map: column '" + it.substr(0, eq) + "' mapped twice");
  }
  return out;
}

int run_estimate(const EstimateOptions& o) {
  const TSModel model = load_model_file(o.model_path);
  const GainsFile g = load_gains_file(o.gains_path);
  if (!g.model_fingerprint.empty() && g.model_fingerprint != model_fingerprint(model))
    throw std::invalid_argument("GAINS: the gains file was designed for another model (fingerprint " + g.model_fingerprint +
                                ", this model is " + model_fingerprint(model) + ")");
  g.validate(model.n(), model.p(), model.rules());
  verify::EstimateSettings es;
  es.method = method_of(o.sampling);
  if (!o.xhat0.empty()) {
    if (static_cast<int>(o.xhat0.size()) != model.n())
      throw std::invalid_argument("--xhat0: expected " + std::to_string(model.n()) + " values (one per state), got " +
                                  std::to_string(o.xhat0.size()));
    es.xhat0 = Eigen::Map<const Vec>(o.xhat0.data(), model.n());
    if (!es.xhat0.allFinite()) throw std::invalid_argument("--xhat0: values must be finite");
  }
  verify::LogReadSettings ls;
  ls.sample_time = o.sampling.sample_time;
  ls.column_map = parse_map(o.map);
  if (!o.csv.empty()) check_output_path(o.csv, "--csv");
  if (!o.plot.empty()) check_plot_path(o.plot, "--plot");
  const verify::SampleLog log = verify::read_sample_log(o.data, model, ls);
  if (!o.plot.empty() && static_cast<int>(log.state_columns.size()) != model.n())
    throw std::invalid_argument("--plot: the log has " + std::to_string(log.state_columns.size()) + " of the " +
                                std::to_string(model.n()) +
                                " states; the plot draws the estimate against the true states (--csv writes the "
                                "estimate alone)");
  const verify::EstimateResult r = verify::estimate(model, g, log, es);

  std::ostringstream text;
  nlohmann::json j;
  text << "Estimate of " << model.name << " with " << o.gains_path << " (condition " << g.condition << ") on " << o.data
       << ": " << log.rows() << " samples, T = " << fmt(log.sample_time) << " s"
       << (o.sampling.sample_time ? "" : " (the log's spacing)") << "\n  " << r.message << "\n";
  j["message"] = r.message;
  j["finite"] = r.finite;
  j["samples"] = r.t.size();
  j["sample_time"] = r.sample_time;
  nlohmann::json per_state = nlohmann::json::object();
  if (!r.state_columns.empty()) text << "  state      final |e|      RMS e\n";
  for (std::size_t k = 0; k < r.state_columns.size(); ++k) {
    const std::string& name = model.states[static_cast<std::size_t>(r.state_columns[k])];
    const Eigen::Index i = static_cast<Eigen::Index>(k);
    char line[160];
    std::snprintf(line, sizeof line, "  %-8s  %12.4g  %12.4g\n", name.c_str(), r.final_error(i), r.rms_error(i));
    text << line;
    per_state[name] = {{"final_error", json_number(r.final_error(i))}, {"rms_error", json_number(r.rms_error(i))}};
  }
  j["states"] = per_state;
  if (std::isfinite(r.estimate_time_in_domain)) {
    text << "  the estimate was inside the design domain for " << fmt(100.0 * r.estimate_time_in_domain, 4)
         << " % of the samples\n";
    j["estimate_time_in_domain"] = r.estimate_time_in_domain;
  }
  // Against the certificate at the log's period; with every state logged, the run itself too.
  const bool full = static_cast<int>(r.state_columns.size()) == model.n();
  std::vector<Vec> x;
  if (full)
    for (const Vec& v : r.x) {
      Vec xs(model.n());
      for (std::size_t k = 0; k < r.state_columns.size(); ++k) xs(r.state_columns[k]) = v(static_cast<Eigen::Index>(k));
      x.push_back(xs);
    }
  const std::size_t rows = r.t.size();
  const std::vector<Vec> u(log.u.begin(), log.u.begin() + static_cast<std::ptrdiff_t>(rows)),
      y(log.y.begin(), log.y.begin() + static_cast<std::ptrdiff_t>(rows));
  report_sampled_run(text, j, model, g, verify::DiscreteObserver(model, g, r.sample_time, es.method), x, r.xhat, u, y);

  if (!o.csv.empty()) {
    verify::write_estimate_csv(o.csv, model, r);
    text << "  CSV: " << o.csv << "\n";
  }
  if (!o.plot.empty()) {
    verify::plot_simulation(o.plot, model, verify::as_simulation_result(model, g, r));
    text << "  plot: " << o.plot << "\n";
  }
  if (o.json) std::cout << j.dump(2) << "\n"; else std::cout << text.str();
  return r.finite ? kExitOk : kExitNotVerified;
}

}  // namespace

Runner add_estimate(CLI::App& app) {
  auto o = std::make_shared<EstimateOptions>();
  add_model_and_gains(app, o->model_path, o->gains_path);
  app.add_option("--data", o->data, "The log: CSV with t, u_<input>, y_<output> (and optionally the true states)")
      ->required()
      ->check(CLI::ExistingFile);
  add_sample_time_options(app, o->sampling, "The sample period [s] the log's rows must be spaced by (default: the log's spacing)",
                          SampleTimeFlag::Independent);
  app.add_option("--xhat0", o->xhat0, "Initial estimate, one value per state, separated by spaces or commas (default: zero)")
      ->expected(-1)
      ->delimiter(',');
  app.add_option("--map", o->map, "COLUMN=NAME: read the log column COLUMN (t, u_<input>, y_<output>, a state) from NAME")
      ->expected(-1);
  app.add_option("--csv", o->csv, "Write t, NAME_hat, e_NAME per sample as CSV");
  app.add_option("--plot", o->plot, "Write the estimate against the true states (the log must have every state); the format by the "
                 "extension: .png, .pdf or .svg");
  app.add_flag("--json", o->json, "Print one JSON object");
  return [o] { return run_estimate(*o); };
}

}  // namespace tsobs::cli
