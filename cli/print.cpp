#include "print.hpp"

#include "tsobs/model/model_file.hpp"
#include "tsobs/model/sector_model.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace tsobs::cli {

std::string rule_label(const TSModel& model, int rule) {
  std::ostringstream s;
  s << "rule " << rule + 1;
  const int P = static_cast<int>(model.premises.size());
  if (P > 0) {
    s << " (";
    for (int j = 0; j < P; ++j)
      s << (j ? ", " : "") << model.premises[j].name << (rule_bit(rule, j, P) ? " Big" : " Small");
    s << ")";
  }
  return s.str();
}


void print_model(std::ostream& os, const TSModel& model) {
  os << "Model " << model.name << ": " << model.n() << " states, " << model.m() << " input(s), "
     << model.p() << " output(s), " << model.rules() << " rules\n";
  os << "  states:  ";
  for (const auto& s : model.states) os << s << " ";
  os << "\n  outputs: ";
  for (int k = 0; k < model.p(); ++k) {
    os << (k < static_cast<int>(model.outputs.size()) ? model.outputs[k] : "y" + std::to_string(k + 1));
    // Name the measured state when the row of C selects one.
    int nz = 0, idx = -1;
    for (int j = 0; j < model.n(); ++j)
      if (model.C(k, j) != 0.0) { ++nz; idx = j; }
    const std::string& name = k < static_cast<int>(model.outputs.size()) ? model.outputs[k] : model.states[idx];
    if (nz == 1 && model.C(k, idx) == 1.0 && name != model.states[idx]) os << " = " << model.states[idx];
    os << " ";
  }
  os << "\n";
  if (model.premises.empty()) {
    os << "  premises: none (local models given directly)\n";
  } else {
    os << "  premises (" << model.premises.size() << ")" << (model.sector ? ", ranges certified by interval arithmetic" : "")
       << ":\n";
    for (std::size_t j = 0; j < model.premises.size(); ++j) {
      const Premise& pr = model.premises[j];
      os << "    " << pr.name << (pr.expression.empty() ? "" : " = " + pr.expression) << (model.sector ? "\n      certified" : "")
         << " in [" << fmt(pr.min, 8) << ", " << fmt(pr.max, 8) << "]";
      if (model.sector) os << ",";
      if (model.sector) {
        const auto& r = model.sector->report.premises[j];
        os << " sampled [" << fmt(r.sampled_lo, 8) << ", " << fmt(r.sampled_hi, 8) << "] (" << r.boxes << " boxes"
           << (r.converged ? "" : ", box budget spent: the certified range is wider than it need be") << ")";
      }
      if (!pr.depends_on.empty()) {
        os << (model.sector ? "\n      depends on" : "  depends on");
        for (int s : pr.depends_on) os << " " << model.states[s] << (model.state_measured(s) ? " (measured)" : " (not measured)");
      }
      if (model.sector) os << "; |grad " << pr.name << "| <= " << fmt(model.sector->report.premises[j].lipschitz, 6) << " (certified)";
      os << "\n";
    }
    if (model.sector)
      os << "  " << model.rules() << " rules = 2^" << model.premises.size()
         << " (Table 2 order: premise 1 the most significant bit, Big = its max); exact on the domain: sum_i h_i A_i = A(x)\n";
    os << "  premises measured: " << (model.premises_measured() ? "yes" : "no (they depend on unmeasured states)")
       << "\n";
  }
  if (model.domain) {
    os << "  domain:";
    for (int j = 0; j < model.n(); ++j)
      os << " " << model.states[j] << " in [" << fmt(model.domain->lo(j), 5) << ", " << fmt(model.domain->hi(j), 5) << "]";
    os << "\n";
  }
  if (model.sector) {
    const SectorReport& rep = model.sector->report;
    os << "  Jacobian box (dmvt): ";
    if (!rep.jacobian_note.empty()) {
      os << "none - " << rep.jacobian_note << "\n";
    } else {
      os << rep.jacobian_entries.size() << " entr" << (rep.jacobian_entries.size() == 1 ? "y varies" : "ies vary") << ", "
         << model.jacobian_vertices.size() << " vertices" << (model.jacobian_vertices_from == Provenance::Given ? " (the file's own, checked by sampling)" : ", certified") << "\n";
      for (const auto& [at, range] : rep.jacobian_entries)
        os << "    J" << at << " in [" << fmt(range.lo, 8) << ", " << fmt(range.hi, 8) << "]\n";
    }
    os << "  construction: certified premise ranges " << fmt(rep.range_time_s * 1e3, 3) << " ms, whole model "
       << fmt(rep.total_time_s * 1e3, 3) << " ms\n";
  }
  os << "Rules and eigenvalues of A_i:\n";
  for (int i = 0; i < model.rules(); ++i) {
    Eigen::EigenSolver<Mat> es(model.A[i], false);
    // Parts below 1e-10·‖A_i‖ are rounding (the FJRM's zero eigenvalue comes out as ~1e-14).
    const double tiny = 1e-10 * model.A[i].norm();
    os << "  " << rule_label(model, i) << ":";
    for (int k = 0; k < es.eigenvalues().size(); ++k) {
      std::complex<double> ev = es.eigenvalues()(k);
      if (std::abs(ev.real()) < tiny) ev.real(0.0);
      if (std::abs(ev.imag()) < tiny) ev.imag(0.0);
      os << "  " << fmt_complex(ev, 4, 1e-12 * std::max(1.0, std::abs(ev)));
    }
    os << "\n";
  }
}

void print_detectability(std::ostream& os, const TSModel& model, const DetectabilityReport& rep) {
  os << "Detectability (SVD rank tolerance " << fmt(rep.tolerance, 3) << "):\n";
  os << "  " << (rep.detectable ? "detectable: every mode with Re(lambda) >= -alpha is seen by the outputs"
                                 : "NOT detectable")
     << "\n";
  const int k = static_cast<int>(rep.common_unobservable_basis.cols());
  bool any_mode = false;
  for (const auto& m : rep.modes) any_mode = any_mode || m.undetectable;
  if (k > 0 || any_mode) {
    std::istringstream lines(describe_unobservable(rep, model));
    for (std::string line; std::getline(lines, line);) os << "    " << line << "\n";
  }
  if (k > 0) {
    os << "  observable quotient: " << model.n() - k << " states (ker T = the common unobservable subspace);"
       << " write it with --write-quotient FILE\n";
  } else {
    os << "  no common unobservable subspace\n";
  }
  if (!rep.detectable)
    os << "  No observer with a common Lyapunov matrix can make this error decay: design the "
          "quotient model, or add a sensor that sees this mode.\n";
  if (rep.certificate) os << "  infeasibility certificate available: " << rep.certificate->reason << "\n";
}

nlohmann::json analyze_json(const TSModel& model, const DetectabilityReport& rep) {
  nlohmann::json j;
  j["name"] = model.name;
  j["states"] = model.states;
  j["outputs"] = model.outputs;
  j["inputs"] = model.inputs;
  j["rules"] = model.rules();
  j["premises"] = nlohmann::json::array();
  for (std::size_t k = 0; k < model.premises.size(); ++k) {
    const Premise& pr = model.premises[k];
    nlohmann::json jp = {{"name", pr.name}, {"min", pr.min}, {"max", pr.max}};
    jp["depends_on"] = nlohmann::json::array();
    for (int s : pr.depends_on) jp["depends_on"].push_back({{"state", model.states[s]}, {"measured", model.state_measured(s)}});
    if (model.sector) {
      const auto& r = model.sector->report.premises[k];
      jp["expression"] = pr.expression;
      jp["certified"] = {r.certified.lo, r.certified.hi};
      jp["sampled"] = {r.sampled_lo, r.sampled_hi};
      jp["lipschitz"] = json_number(r.lipschitz);
      jp["boxes"] = r.boxes;
    }
    j["premises"].push_back(jp);
  }
  if (model.sector) {
    j["sector"] = {{"range_time_s", model.sector->report.range_time_s}, {"total_time_s", model.sector->report.total_time_s},
                   {"jacobian_vertices", model.jacobian_vertices.size()}, {"jacobian_note", model.sector->report.jacobian_note}};
  }
  j["premises_measured"] = model.premises_measured();
  j["detectable"] = rep.detectable;
  j["tolerance"] = rep.tolerance;
  j["unobservable_basis"] = nlohmann::json::array();
  for (int c = 0; c < rep.common_unobservable_basis.cols(); ++c) {
    std::vector<double> v(rep.common_unobservable_basis.col(c).data(),
                          rep.common_unobservable_basis.col(c).data() + rep.common_unobservable_basis.rows());
    j["unobservable_basis"].push_back(v);
  }
  j["unobservable_description"] = rep.common_unobservable_basis.cols() ? describe_unobservable(rep, model) : "";
  j["undetectable_modes"] = nlohmann::json::array();
  for (const auto& m : rep.modes)
    if (m.undetectable)
      j["undetectable_modes"].push_back({{"rule", m.rule + 1}, {"re", m.eigenvalue.real()}, {"im", m.eigenvalue.imag()}});
  j["eigenvalues"] = nlohmann::json::array();
  for (int i = 0; i < model.rules(); ++i) {
    Eigen::EigenSolver<Mat> es(model.A[i], false);
    nlohmann::json ev = nlohmann::json::array();
    for (int k = 0; k < es.eigenvalues().size(); ++k)
      ev.push_back({es.eigenvalues()(k).real(), es.eigenvalues()(k).imag()});
    j["eigenvalues"].push_back(ev);
  }
  return j;
}

nlohmann::json quotient_model_json(const TSModel& q) {
  nlohmann::json j;
  j["name"] = q.name;
  j["states"] = q.states;
  j["inputs"] = q.inputs;
  j["outputs"] = q.outputs;
  j["rules"] = nlohmann::json::array();
  for (int i = 0; i < q.rules(); ++i) j["rules"].push_back({{"A", matrix_to_json(q.A[i])}, {"B", matrix_to_json(q.B[i])}});
  j["C"] = matrix_to_json(q.C);
  return j;
}

}  // namespace tsobs::cli
