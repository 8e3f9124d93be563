#include "sample_period_report.hpp"
#include "design_options.hpp"
#include "print.hpp"

#include <chrono>

namespace tsobs::cli {

void add_sample_time_options(CLI::App& app, SampleTimeOptions& o, const std::string& help, SampleTimeFlag kind) {
  CLI::Option* ts =
      app.add_option("--sample-time", o.sample_time, help)->check(finite_number("the sample period in seconds", 0.0, true));
  if (kind == SampleTimeFlag::Required) ts->required();
  CLI::Option* method = app.add_option(
      "--method", o.method, "Discretisation of the observer over one period with u, y held: euler | rk4 (docs/design.md §12)");
  if (kind == SampleTimeFlag::Optional) method->needs(ts);
}

verify::DiscreteMethod method_of(const SampleTimeOptions& o) { return verify::parse_discrete_method(o.method, "--method"); }

SamplePeriodReport run_sample_period(const TSModel& model, const GainsFile& gains, double sample_time,
                                     verify::DiscreteMethod method, bool other_model) {
  const auto t0 = std::chrono::steady_clock::now();
  verify::SamplePeriodSettings s;
  s.method = method;
  s.other_model = other_model;
  SamplePeriodReport r;
  r.at = verify::certify_sample_period(model, gains, sample_time, s);
  r.max = verify::max_sample_time(model, gains, s);
  r.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void print_sample_period(std::ostream& os, const SamplePeriodReport& r) {
  const verify::SamplePeriodCertificate& c = r.at;
  os << "Sample period " << fmt(c.sample_time) << " s, " << verify::to_string(c.method) << " observer (u, y held over "
     << "the period): " << c.vertices << " vertex maps\n";
  long shown = 0;
  for (const auto& b : c.blocks) {
    if (shown >= 5) break;
    ++shown;
    os << "  " << b.name << ": lambda_max " << fmt(b.lambda_max) << ", rounding bound " << fmt(b.proof_bound, 3)
       << (b.proved ? "  proved" : "  NOT proved") << "\n";
  }
  if (shown > 0 && c.vertices > shown) os << "  (the " << shown << " worst of " << c.vertices << ")\n";
  os << "Sample-time verdict: " << verify::to_string(c.verdict) << " - " << c.message << "\n";
  os << "  covers: " << c.guarantee << "\n";
  for (const std::string& a : c.assumptions) os << "  assuming (not proved by tsobs): " << a << "\n";
  os << "  between samples: " << c.defect_note << "\n";
  os << "max_sample_time (" << verify::to_string(r.max.method) << "): "
     << (r.max.verdict == verify::Verdict::Verified ? fmt(r.max.max_sample_time) + " s" : std::string("n/a")) << " - "
     << r.max.message << " (" << r.max.trials << " trial periods, " << fmt(r.time_s, 3) << " s)\n";
}

nlohmann::json sample_period_json(const SamplePeriodReport& r) {
  const verify::SamplePeriodCertificate& c = r.at;
  nlohmann::json blocks = nlohmann::json::array();
  for (const auto& b : c.blocks)
    blocks.push_back({{"name", b.name}, {"lambda_max", json_number(b.lambda_max)}, {"proof_bound", json_number(b.proof_bound)},
                      {"proved", b.proved}});
  return {{"sample_time_verdict", verify::to_string(c.verdict)},
          {"max_sample_time", json_number(r.max.max_sample_time)},
          {"sample_period",
           {{"sample_time", c.sample_time},
            {"method", verify::to_string(c.method)},
            {"verdict", verify::to_string(c.verdict)},
            {"message", c.message},
            {"rho", json_number(c.rho)},
            {"rho_best", json_number(c.rho_best)},
            {"decay_rate", json_number(c.decay_rate)},
            {"margin", json_number(c.margin)},
            {"proof_bound", json_number(c.proof_bound)},
            {"vertices", c.vertices},
            {"worst_blocks", blocks},
            {"observer_proved", c.observer_proved()},
            {"assumptions", c.assumptions},
            {"guarantee", c.guarantee},
            {"between_samples", c.defect_note},
            {"max_sample_time", json_number(r.max.max_sample_time)},
            {"max_sample_time_verdict", verify::to_string(r.max.verdict)},
            {"max_sample_time_message", r.max.message},
            {"max_sample_time_boundary", json_number(r.max.boundary_estimate)},
            {"max_sample_time_interval", r.max.interval},
            {"time_s", r.time_s}}}};
}

void report_sampled_run(std::ostream& os, nlohmann::json& j, const TSModel& model, const GainsFile& gains,
                        const verify::DiscreteObserver& observer, const std::vector<Vec>& x, const std::vector<Vec>& xhat,
                        const std::vector<Vec>& u, const std::vector<Vec>& y) {
  verify::SamplePeriodSettings ss;
  ss.method = observer.method();
  const verify::SamplePeriodCertificate c = verify::certify_sample_period(model, gains, observer.sample_time(), ss);
  j["sample_time"] = observer.sample_time();
  j["method"] = verify::to_string(observer.method());
  j["sample_time_verdict"] = verify::to_string(c.verdict);
  j["rho"] = json_number(c.rho);
  os << "  sample-period certificate at T = " << fmt(observer.sample_time()) << " s (" << verify::to_string(observer.method())
     << "): " << verify::to_string(c.verdict) << (c.covers_observer ? ", covers the observer" : ", does not cover the observer")
     << (std::isfinite(c.rho) ? ", rho = " + fmt(c.rho, 8) : std::string()) << "\n";
  if (c.verdict != verify::Verdict::Verified || !(c.rho < 1.0)) {
    os << "  (" << c.message << ")\n";
    return;
  }
  if (x.empty()) return;  // no true states to check the run against
  const verify::DefectEnvelope e = verify::check_defect_envelope(observer, gains.P, c.rho, x, xhat, u, y);
  j["max_defect_P"] = e.max_defect;
  j["ball_radius_P"] = e.ball_radius;
  j["envelope_ratio"] = e.worst_ratio;
  os << "  plant motion between samples: max ||d_k||_P = " << fmt(e.max_defect, 4) << ", so the error settles in "
     << "||e||_P <= " << fmt(e.ball_radius, 4) << " (final ||e||_P = " << fmt(e.final_error, 4) << ")\n";
  os << "  ||e_k||_P against the certified bound rho^k ||e_0||_P + sum rho^(k-1-j) ||d_j||_P: worst ratio "
     << fmt(e.worst_ratio, 4)
     << (e.worst_ratio <= 1.0 ? " (<= 1: the run obeys the certificate)"
                              : c.covers_observer ? " (> 1: the run leaves what the certificate covers, e.g. the domain)"
                                                  : " (> 1: the certificate does not cover this observer)")
     << "\n";
}

}  // namespace tsobs::cli
