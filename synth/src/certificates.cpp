// A run's dual point as a certificate candidate (certificates.hpp).

#include "tsobs/synth/certificates.hpp"

#include "tsobs/model/model_file.hpp"  // model_fingerprint
#include "reduced_basis.hpp"

#include <algorithm>

namespace tsobs::synth {

std::optional<LmiCertificate> dual_certificate(const TSModel& model, const DesignSettings& settings,
                                               const DesignRun& run, CertificatePurpose purpose) {
  // A reduced run's dual is of the reduced problem: the same bound blocks, and per rule a
  // multiplier Z_r of N_Vᵀ M_i N_V, which is Z = N_V Z_r N_Vᵀ for the full block M_i: the
  // Lagrangian terms agree (⟨N_V Z_r N_Vᵀ, F⟩ = ⟨Z_r, N_Vᵀ F N_V⟩) and the gain's vanish
  // (V N_V = 0), so Z is a multiplier of the full problem with unbounded gains, which verify
  // re-checks as any other.
  const Formulation& f = run.reduced ? run.reduced_formulation : run.formulation;
  const std::vector<Mat>& dual = run.result.dual;
  if (dual.empty() || dual.size() != f.problem.blocks.size() || f.alpha_var >= 0) return std::nullopt;
  // verify rebuilds the condition's own blocks; the discrete observer's blocks
  // (DesignSettings::sample_time) have no adjoint there, so this dual point certifies nothing it
  // can check.
  if (!f.discrete_blocks.empty()) return std::nullopt;
  if (run.reduced && f.problem.blocks.size() - f.bound_blocks.size() != run.formulation.problem.blocks.size() -
                                                                          run.formulation.bound_blocks.size())
    return std::nullopt;  // a rule block that the elimination dropped (C of full rank): no map
  const detail::CSplit cs = detail::split_c(model.C);
  LmiCertificate c;
#ifdef TSOBS_VERSION
  c.tool_version = TSOBS_VERSION;
#endif
  c.model_name = model.name;
  c.model_fingerprint = model_fingerprint(model);
  c.condition = to_string(settings.condition);
  c.purpose = purpose == CertificatePurpose::Infeasibility ? "infeasibility" : "objective_bound";
  c.objective = to_string(settings.objective);
  c.alpha = f.alpha_fixed;
  if (settings.objective != Objective::MaxBeta) c.beta = settings.beta;
  c.epsilon = settings.epsilon;
  c.trace_normalisation = settings.normalisation == Normalisation::TraceEqualsN;
  c.bound_p = settings.bound_p;
  c.bound_w = settings.bound_w;
  const int n = f.n;
  for (int k = 0; k < static_cast<int>(f.problem.blocks.size()); ++k) {
    const Mat& X = dual[k];
    if (std::find(f.bound_blocks.begin(), f.bound_blocks.end(), k) == f.bound_blocks.end()) {
      Mat Z = 0.5 * (X + X.transpose());  // exactly symmetric
      if (run.reduced) {
        const int full_size = static_cast<int>(Z.rows()) + static_cast<int>(cs.sigma.size());
        const Mat N = detail::blkdiag_identity(cs.kernel, full_size);
        const Mat Zf = N * Z * N.transpose();
        Z = 0.5 * (Zf + Zf.transpose());  // a new expression: Z is not read while written
      }
      if (purpose == CertificatePurpose::Infeasibility && f.gamma_var >= 0 && Z.rows() > n) {
        Z.topRightCorner(n, Z.cols() - n).setZero();
        Z.bottomLeftCorner(Z.rows() - n, n).setZero();
        Z.bottomRightCorner(Z.rows() - n, Z.cols() - n).setZero();
      }
      c.Z.push_back(std::move(Z));
      continue;
    }
    const std::string& name = f.problem.blocks[k].name;
    const Mat Y = 0.5 * (X + X.transpose());
    if (name == "P >= I" || name == "P > 0") c.Z_normalisation = Y;
    else if (name == "P <= kP I") c.Z_bound_p = Y;
    else c.Z_bound_w.push_back(Y);  // "||W_i|| <= kW", in gain order
  }
  return c;
}

}  // namespace tsobs::synth
