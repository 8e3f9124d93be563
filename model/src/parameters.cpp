// Physical parameters and rebuilt models (parameters.hpp, docs/design.md §11).
#include "tsobs/model/parameters.hpp"

#include "tsobs/model/fjrm.hpp"
#include "tsobs/model/sector_model.hpp"

#include <stdexcept>

namespace tsobs {

namespace {

std::vector<std::pair<std::string, double*>> fjrm_slots(FjrmParams& p) {
  return {{"Jm", &p.Jm}, {"Jg", &p.Jg}, {"Ja", &p.Ja}, {"k1", &p.k1}, {"k2", &p.k2},
          {"k3", &p.k3}, {"Ka", &p.Ka}, {"Dg", &p.Dg}, {"Da", &p.Da}, {"Fv", &p.Fv}};
}

}  // namespace

std::vector<std::pair<std::string, double>> model_parameters(const TSModel& model) {
  std::vector<std::pair<std::string, double>> out;
  if (model.sector) {
    const QuasiLpvPlant& q = model.sector->source;
    for (std::size_t i = 0; i < q.parameter_names.size(); ++i) out.push_back({q.parameter_names[i], q.parameter_values[i]});
  } else if (const auto* f = dynamic_cast<const FjrmPlant*>(model.plant.get())) {
    FjrmParams p = f->params();
    for (const auto& [name, slot] : fjrm_slots(p)) out.push_back({name, *slot});
  }
  return out;
}

TSModel with_parameter(const TSModel& model, const std::string& name, double value) {
  TSModel out;
  if (model.sector) {
    QuasiLpvPlant q = model.sector->source;
    std::size_t i = 0;
    while (i < q.parameter_names.size() && q.parameter_names[i] != name) ++i;
    if (i == q.parameter_names.size()) throw std::invalid_argument("parameter '" + name + "': not a parameter of the model");
    q.parameter_values[i] = value;
    out = make_sector_model(q, model.sector->settings);
    if (model.jacobian_vertices_from == Provenance::Given) {
      out.jacobian_vertices = model.jacobian_vertices;
      out.jacobian_vertices_from = Provenance::Given;
    }
  } else if (const auto* f = dynamic_cast<const FjrmPlant*>(model.plant.get())) {
    FjrmOptions o = f->options();
    bool found = false;
    for (const auto& [n, slot] : fjrm_slots(o.params))
      if (n == name) {
        *slot = value;
        found = true;
      }
    if (!found) throw std::invalid_argument("parameter '" + name + "': not a parameter of the FJRM");
    out = make_fjrm_model(o);
    out.name = model.name;
    return out;
  } else {
    throw std::invalid_argument("the model has no physical parameters (a general T-S model file)");
  }
  out.name = model.name;
  out.mismatch = model.mismatch;
  out.beta_required_structured = model.beta_required_structured;
  out.beta_required_structured_from = model.beta_required_structured_from;
  if (model.beta_required_upper_from == Provenance::Given) {
    out.beta_required_upper = model.beta_required_upper;
    out.beta_required_upper_from = Provenance::Given;
  }
  out.validate();
  return out;
}

}  // namespace tsobs
