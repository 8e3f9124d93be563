#pragma once
// The dual certificate of a design condition's LMI system (docs/design.md §6.3): the matrices
// Z_k ⪰ 0 of a Farkas certificate ("no design exists") or of a bound on the optimum. Written by
// `tsobs design --certificate FILE`, re-checked by `tsobs verify MODEL FILE` from the model and
// this file alone (verify rebuilds every block itself).
//
// The system it speaks about: for every rule i (Jacobian vertex v for dmvt), with W_i = P G_i,
//   M_i(P, W_i, θ) ⪯ −m I      (the condition's block, docs/design.md §3, with α fixed)
// where θ is the condition's scalar — γ = 1/β² (lipschitz) or β² (structured) — fixed to
// `beta` or free (θ ≥ 0) when `beta` is absent, and the design set
//   I ⪯ P ⪯ κ_P I (or tr P = n, P ⪰ 0, P ⪯ κ_P I),   ‖W_i‖₂ ≤ κ_W,
// each bound only when given. Z holds one matrix per rule block; the bound-block matrices are
// the multipliers of the design set's constraints (they sharpen the bound, they are optional).
// Schema (version 1) fields are those of LmiCertificate below.

#include "tsobs/model/ts_model.hpp"

#include <nlohmann/json.hpp>

#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace tsobs {

inline constexpr int kCertificateSchemaVersion = 1;
inline constexpr const char* kCertificateKind = "tsobs-dual-certificate";

class CertificateFileError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct LmiCertificate {
  int schema_version = kCertificateSchemaVersion;
  std::string tool_version;
  std::string model_name;
  std::string model_fingerprint;
  std::string condition;  ///< nominal | lipschitz | structured | dmvt
  /// What the dual was made for: "infeasibility" (Farkas: no design with margin m) or
  /// "objective_bound" (a bound on the optimum of the objective, docs/design.md §6.3).
  std::string purpose = "infeasibility";
  std::string objective;  ///< feasible | max-beta | max-alpha (the run's)
  double alpha = 0.0;     ///< the decay rate of the system (max-alpha: the α it refutes)
  /// β of the system (θ = 1/β² or β²) when fixed; nullopt: θ free, θ ≥ 0.
  std::optional<double> beta;
  double epsilon = 1e-6;  ///< the run's margin (information: the proof states its own margin)
  bool trace_normalisation = false;  ///< tr P = n instead of P ⪰ I
  std::optional<double> bound_p;     ///< κ_P
  std::optional<double> bound_w;     ///< κ_W
  std::vector<Mat> Z;                ///< one per rule / Jacobian vertex block
  Mat Z_normalisation;               ///< multiplier of I − P ⪯ 0 (or −P ⪯ 0); empty: none
  Mat Z_bound_p;                     ///< multiplier of P − κ_P I ⪯ 0; empty: none
  std::vector<Mat> Z_bound_w;        ///< per gain, multiplier of −[κ_W I, W; Wᵀ, κ_W I] ⪯ 0; empty: none

  /// Throws CertificateFileError naming the field (dimensions, finiteness, symmetry, values).
  void validate(int n, int p, int blocks, int block_size) const;
};

nlohmann::json certificate_to_json(const LmiCertificate& c);
/// Throws CertificateFileError naming the field.
LmiCertificate certificate_from_json(const nlohmann::json& j);
/// True when the JSON text of a file is a dual certificate (its "kind"), not a gains file.
bool is_certificate_json(const nlohmann::json& j);
LmiCertificate load_certificate_file(const std::string& path);
/// True when the file parses as JSON and its "kind" is a dual certificate's (so that `tsobs
/// verify` can take either a gains file or a certificate); false on any read or parse error,
/// which the gains-file reader then reports.
bool is_certificate_file(const std::string& path);
/// Atomic write (temp file + rename), as for gains files.
void write_certificate_file_atomic(const std::string& path, const LmiCertificate& c);

}  // namespace tsobs
